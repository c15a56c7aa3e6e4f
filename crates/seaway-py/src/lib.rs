//! `seaway._core`: the navigation environment for Python. `Env` is one copy, `VecEnv` many
//! stepped in Rust threads with the GIL released; both write observations straight into the
//! caller's NumPy arrays (the buffer protocol), so the Python package (`python/seaway`) wraps
//! them in Gymnasium's interfaces without copying twice. Every error is the Rust error's
//! message as a Python `ValueError`; nothing here panics on input.

use pyo3::buffer::PyBuffer;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;
use seaway_sim::env::{EnvError, NavEnv, World};
use seaway_sim::gym::{Env as GymEnv, ResetOptions};
use std::path::Path;
use std::sync::Arc;

fn err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn load(scenario: &str, fuel_model: Option<&str>) -> PyResult<Arc<World>> {
    World::load(scenario, fuel_model.map(Path::new)).map_err(err)
}

/// The caller's array as a buffer of `len` values, writable in C order, or an error naming it.
fn writable<T: pyo3::buffer::Element>(
    dst: &Bound<'_, PyAny>,
    len: usize,
    what: &str,
) -> PyResult<PyBuffer<T>> {
    let b = PyBuffer::<T>::get(dst)?;
    if b.item_count() != len || !b.is_c_contiguous() || b.readonly() {
        return Err(err(format!(
            "{what}: a writable C-contiguous array of {len} values is needed, got {} values",
            b.item_count()
        )));
    }
    Ok(b)
}

/// Copies `src` into the caller's array, which must hold exactly `src.len()` values.
fn fill<T: pyo3::buffer::Element + Copy>(
    py: Python<'_>,
    dst: &Bound<'_, PyAny>,
    src: &[T],
    what: &str,
) -> PyResult<()> {
    writable::<T>(dst, src.len(), what)?.copy_from_slice(py, src)
}

/// A caller's array, checked to hold `len` values writable in C order, as a raw pointer the
/// worker threads write through while the GIL is released.
struct Out<T> {
    ptr: *mut T,
    len: usize,
    // Holds the array (and its buffer export) alive until the writes are done.
    _buf: PyBuffer<T>,
}

// SAFETY: the pointer is into a buffer the `PyBuffer` keeps exported and alive; the worker
// threads write disjoint elements of it (copy i writes its own rows) while this call holds it.
unsafe impl<T> Send for Out<T> {}
unsafe impl<T> Sync for Out<T> {}

impl<T: pyo3::buffer::Element> Out<T> {
    fn new(dst: &Bound<'_, PyAny>, len: usize, what: &str) -> PyResult<Out<T>> {
        let b = writable::<T>(dst, len, what)?;
        Ok(Out {
            ptr: b.buf_ptr() as *mut T,
            len,
            _buf: b,
        })
    }

    /// Elements `i·w .. (i+1)·w`.
    ///
    /// # Safety
    /// No two live slices may overlap: each caller takes its own row `i`.
    #[allow(clippy::mut_from_ref)]
    unsafe fn row(&self, i: usize, w: usize) -> &mut [T] {
        assert!((i + 1) * w <= self.len);
        // SAFETY: in bounds (above); disjoint by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(i * w), w) }
    }
}

/// The spaces of an environment: `(state_low, state_high, image_shape, image_low, image_high,
/// action_low, action_high)`.
type Spaces = (Vec<f32>, Vec<f32>, Vec<usize>, f32, f32, Vec<f32>, Vec<f32>);

fn spaces(env: &NavEnv) -> Spaces {
    let o = GymEnv::observation_space(env);
    let a = GymEnv::action_space(env);
    (
        o.state.low,
        o.state.high,
        o.image_shape.map(|s| s.to_vec()).unwrap_or_default(),
        o.image_low,
        o.image_high,
        a.low,
        a.high,
    )
}

fn prewarm(py: Python<'_>, world: &World) -> PyResult<()> {
    let pool = world.scenario.traffic.seed_pool;
    py.detach(|| world.prewarm(0..pool)).map_err(err)
}

/// The episode so far, as `info` reports it.
type Progress = (f64, f64, Option<f64>, usize, f64, String);

/// `(fuel_t, co2_t, min_cpa_nm, steps, distance_nm, outcome)`, the outcome as `metrics.json`
/// spells it (`running`, `arrival`, `collision`, …).
fn progress(env: &NavEnv) -> Progress {
    let m = &env.metrics;
    let outcome = serde_json::to_value(m.outcome)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default();
    (
        m.afc,
        m.co2_t,
        m.min_cpa_nm,
        m.steps,
        m.distance_nm,
        outcome,
    )
}

/// One environment of a scenario (`case1`, `case2`, `case3` or a scenario TOML path), with the
/// physics fuel formula or a trained model (`seaway fuel train`).
#[pyclass(module = "seaway._core")]
struct Env {
    env: NavEnv,
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (scenario, fuel_model=None))]
    fn new(scenario: &str, fuel_model: Option<&str>) -> PyResult<Self> {
        let world = load(scenario, fuel_model)?;
        Ok(Env {
            env: NavEnv::new(world).map_err(err)?,
        })
    }

    /// `(state_low, state_high, image_shape, image_low, image_high, action_low, action_high)`.
    fn spaces(&self) -> Spaces {
        spaces(&self.env)
    }

    /// Builds the traffic of every realisation the scenario plays (its `seed_pool`) now, in
    /// parallel, so that no later reset waits for one to be generated.
    fn prewarm(&self, py: Python<'_>) -> PyResult<()> {
        prewarm(py, &self.env.world)
    }

    /// The scenario's name.
    fn scenario(&self) -> String {
        self.env.world.scenario.name.clone()
    }

    /// Starts an episode on traffic seed `seed` at curriculum episode `episode` and writes the
    /// first observation into `state` and `image` (float32 arrays of the spaces' sizes).
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: u64,
        episode: u64,
        state: &Bound<'_, PyAny>,
        image: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        GymEnv::reset(&mut self.env, seed, ResetOptions { episode }).map_err(err)?;
        self.write(py, state, image)
    }

    /// One step with `action` (heading change in degrees, speed through water in knots);
    /// writes the observation and returns `(reward, terminated, truncated)`.
    fn step(
        &mut self,
        py: Python<'_>,
        action: Vec<f32>,
        state: &Bound<'_, PyAny>,
        image: &Bound<'_, PyAny>,
    ) -> PyResult<(f64, bool, bool)> {
        let t = GymEnv::step(&mut self.env, &action).map_err(err)?;
        self.write(py, state, image)?;
        Ok((t.reward, t.terminated, t.truncated))
    }

    /// `(fuel_t, co2_t, min_cpa_nm, steps, distance_nm, outcome)` of the episode so far.
    fn progress(&self) -> Progress {
        progress(&self.env)
    }

    /// The episode's metrics as JSON (`seaway eval --json`'s per-episode object).
    fn metrics_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.env.metrics).map_err(err)
    }

    /// The rendered scene: `(height, width, rgb bytes)`.
    fn render(&self) -> (usize, usize, Vec<u8>) {
        let c = seaway_sim::render::scene(&self.env);
        (c.height, c.width, c.pixels)
    }
}

impl Env {
    fn write(
        &self,
        py: Python<'_>,
        state: &Bound<'_, PyAny>,
        image: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let o = GymEnv::observation(&self.env);
        fill(py, state, o.state, "state")?;
        fill(py, image, o.image, "image")
    }
}

/// `n` copies of one scenario stepped in parallel in Rust threads, the GIL released, into
/// batch arrays. Auto-reset is the caller's (the Python package follows Gymnasium's rules):
/// `step` resets the copies whose `reset` flag is set instead of stepping them.
#[pyclass(module = "seaway._core")]
struct VecEnv {
    envs: Vec<NavEnv>,
    state_dim: usize,
    image_len: usize,
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (scenario, num_envs, fuel_model=None))]
    fn new(scenario: &str, num_envs: usize, fuel_model: Option<&str>) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(err("num_envs must be at least 1"));
        }
        let world = load(scenario, fuel_model)?;
        let envs = (0..num_envs)
            .map(|_| NavEnv::new(world.clone()))
            .collect::<Result<Vec<_>, EnvError>>()
            .map_err(err)?;
        let o = GymEnv::observation_space(&envs[0]);
        let (state_dim, image_len) = (o.state.dim(), o.image_len());
        Ok(VecEnv {
            envs,
            state_dim,
            image_len,
        })
    }

    fn spaces(&self) -> Spaces {
        spaces(&self.envs[0])
    }

    /// As `Env.prewarm`.
    fn prewarm(&self, py: Python<'_>) -> PyResult<()> {
        prewarm(py, &self.envs[0].world)
    }

    fn __len__(&self) -> usize {
        self.envs.len()
    }

    /// Resets the copies whose `mask` is set (1) with their `seeds` and `episodes`, and writes
    /// every copy's observation into `states` (n × state) and `images` (n × image).
    fn reset(
        &mut self,
        py: Python<'_>,
        mask: Vec<u8>,
        seeds: Vec<u64>,
        episodes: Vec<u64>,
        states: &Bound<'_, PyAny>,
        images: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let none = vec![[0f32; 2]; n];
        let outs = self.outs(states, images, None)?;
        self.run(py, &none, &mask, &seeds, &episodes, true, &outs)
    }

    /// Steps every copy with its row of `actions` (n × 2 float32), except those whose `reset`
    /// flag is set, which are reset with their `seeds` and `episodes` instead (reward 0, not
    /// done); writes observations, rewards (float64), terminated and truncated (uint8).
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        reset: Vec<u8>,
        seeds: Vec<u64>,
        episodes: Vec<u64>,
        states: &Bound<'_, PyAny>,
        images: &Bound<'_, PyAny>,
        rewards: &Bound<'_, PyAny>,
        terminated: &Bound<'_, PyAny>,
        truncated: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let a = PyBuffer::<f32>::get(actions)?;
        if a.item_count() != 2 * n {
            return Err(err(format!(
                "actions: {} values, the {n} copies need {n} × 2",
                a.item_count()
            )));
        }
        let flat = a.to_vec(py)?;
        let acts: Vec<[f32; 2]> = flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let outs = self.outs(states, images, Some((rewards, terminated, truncated)))?;
        self.run(py, &acts, &reset, &seeds, &episodes, false, &outs)
    }

    /// Copy `i`'s `(fuel_t, co2_t, min_cpa_nm, steps, distance_nm, outcome)` so far.
    fn progress(&self, i: usize) -> PyResult<Progress> {
        let e = self
            .envs
            .get(i)
            .ok_or_else(|| err(format!("no copy {i}")))?;
        Ok(progress(e))
    }

    /// Copy `i`'s episode metrics as JSON; without the track of positions unless `track`
    /// (the bulk of the object, which a vector of copies rarely needs).
    #[pyo3(signature = (i, track=false))]
    fn metrics_json(&self, i: usize, track: bool) -> PyResult<String> {
        let e = self
            .envs
            .get(i)
            .ok_or_else(|| err(format!("no copy {i}")))?;
        if track {
            return serde_json::to_string(&e.metrics).map_err(err);
        }
        let mut m = serde_json::to_value(&e.metrics).map_err(err)?;
        if let Some(o) = m.as_object_mut() {
            o.remove("track");
        }
        serde_json::to_string(&m).map_err(err)
    }
}

/// Where a batch call writes: observations, and for a step the rewards and flags.
struct Outs {
    states: Out<f32>,
    images: Out<f32>,
    step: Option<(Out<f64>, Out<u8>, Out<u8>)>,
}

type StepArrays<'a, 'py> = (
    &'a Bound<'py, PyAny>,
    &'a Bound<'py, PyAny>,
    &'a Bound<'py, PyAny>,
);

impl VecEnv {
    fn outs(
        &self,
        states: &Bound<'_, PyAny>,
        images: &Bound<'_, PyAny>,
        step: Option<StepArrays<'_, '_>>,
    ) -> PyResult<Outs> {
        let n = self.envs.len();
        Ok(Outs {
            states: Out::new(states, n * self.state_dim, "states")?,
            images: Out::new(images, n * self.image_len, "images")?,
            step: match step {
                Some((r, te, tr)) => Some((
                    Out::new(r, n, "rewards")?,
                    Out::new(te, n, "terminated")?,
                    Out::new(tr, n, "truncated")?,
                )),
                None => None,
            },
        })
    }

    /// Resets (where `reset` is set) or steps (unless `only_reset`) each copy in parallel with
    /// the GIL released, writing straight into the caller's arrays.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        py: Python<'_>,
        actions: &[[f32; 2]],
        reset: &[u8],
        seeds: &[u64],
        episodes: &[u64],
        only_reset: bool,
        outs: &Outs,
    ) -> PyResult<()> {
        let n = self.envs.len();
        for (what, len) in [
            ("reset flags", reset.len()),
            ("seeds", seeds.len()),
            ("episodes", episodes.len()),
        ] {
            if len != n {
                return Err(err(format!("{what}: {len} values for {n} copies")));
            }
        }
        let (sd, il) = (self.state_dim, self.image_len);
        let envs = &mut self.envs;
        py.detach(|| {
            envs.par_iter_mut().enumerate().try_for_each(|(i, env)| {
                let (mut r, mut te, mut tr) = (0.0, false, false);
                if reset[i] != 0 {
                    GymEnv::reset(
                        env,
                        seeds[i],
                        ResetOptions {
                            episode: episodes[i],
                        },
                    )?;
                } else if !only_reset {
                    let t = GymEnv::step(env, &actions[i])?;
                    (r, te, tr) = (t.reward, t.terminated, t.truncated);
                }
                let o = GymEnv::observation(env);
                // SAFETY: copy i writes row i of each array only.
                unsafe {
                    outs.states.row(i, sd).copy_from_slice(o.state);
                    outs.images.row(i, il).copy_from_slice(o.image);
                    if let Some((rw, tew, trw)) = &outs.step {
                        rw.row(i, 1)[0] = r;
                        tew.row(i, 1)[0] = u8::from(te);
                        trw.row(i, 1)[0] = u8::from(tr);
                    }
                }
                Ok::<(), EnvError>(())
            })
        })
        .map_err(err)
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<VecEnv>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
