//! Scenarios: everything that defines a navigation task, in one TOML file, validated once.
//!
//! ```toml
//! name = "case1"
//! [time]
//! start = "2024-02-08T00:00:00Z"
//! window_h = 21.0          # the deadline: start + window
//! step_min = 10.0
//! [route]
//! from = [5.60, 78.50]     # [lat °N, lon °E]
//! to = [5.90, 82.20]
//! [own_ship]               # the SPEC.md default bulk carrier
//! loa_m = 190.0
//! ```
//!
//! Tables and their defaults: `region` (the sea south of Sri Lanka), `own_ship`, `traffic`
//! (`source = "embedded"`, 300 vessels), `currents` (`source = "embedded"`), `reward`,
//! `curriculum`, `safety`, `observation`, `episode`. Unknown keys are refused.

use crate::reward::{Curriculum, RewardConfig};
use seaway_core::geo::{BBox, LatLon};
use seaway_core::land::Land;
use seaway_core::time::{parse_utc_ms, UnixMs};
use seaway_fuel::FuelShipType;
use serde::{Deserialize, Serialize};

#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{source_name}: {msg}")]
    Parse { source_name: String, msg: String },
    #[error("{source_name}: field `{field}`: {msg}")]
    Field {
        source_name: String,
        field: String,
        msg: String,
    },
    #[error("unknown scenario `{0}` (built in: case1, case2, case3; or give a TOML file)")]
    Unknown(String),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Region {
    pub lat_min: f64,
    pub lat_max: f64,
    pub lon_min: f64,
    pub lon_max: f64,
}

impl Default for Region {
    fn default() -> Self {
        let b = seaway_core::land::DEFAULT_REGION;
        Self {
            lat_min: b.lat_min_deg,
            lat_max: b.lat_max_deg,
            lon_min: b.lon_min_deg,
            lon_max: b.lon_max_deg,
        }
    }
}

impl Region {
    pub fn bbox(&self) -> BBox {
        BBox::new(self.lat_min, self.lat_max, self.lon_min, self.lon_max)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeWindow {
    /// Start, ISO 8601 UTC.
    pub start: String,
    /// Hours from the start to the deadline.
    pub window_h: f64,
    #[serde(default = "default_step")]
    pub step_min: f64,
}

fn default_step() -> f64 {
    10.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Route {
    /// [lat °N, lon °E]
    pub from: [f64; 2],
    pub to: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OwnShip {
    pub loa_m: f64,
    pub beam_m: f64,
    pub gt: f64,
    pub ship_type: FuelShipType,
    pub stw_min_kn: f64,
    pub stw_max_kn: f64,
    /// ψ̂: the largest heading change per step, degrees.
    pub max_turn_deg: f64,
}

impl Default for OwnShip {
    fn default() -> Self {
        Self {
            loa_m: 190.0,
            beam_m: 32.0,
            gt: 32_000.0,
            ship_type: FuelShipType::BulkCarrier,
            stw_min_kn: 6.0,
            stw_max_kn: 15.0,
            max_turn_deg: 30.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrafficSource {
    /// The embedded default traffic (`seaway ais synth`), generated from the episode's seed.
    Embedded,
    /// Tracks from a Parquet file (imported or generated).
    Tracks,
    /// No traffic.
    None,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Traffic {
    pub source: TrafficSource,
    pub path: Option<String>,
    /// Vessels present at a time (embedded source).
    pub vessels: usize,
    /// Distinct traffic realisations: episode seeds map onto `seed % seed_pool`, so every copy
    /// of the environment shares a bounded set of traffic (about 12.6 MiB each for 300
    /// vessels over a case-1 episode, as `seaway env bench` reports).
    pub seed_pool: u64,
}

impl Default for Traffic {
    fn default() -> Self {
        Self {
            source: TrafficSource::Embedded,
            path: None,
            vessels: 300,
            seed_pool: 16,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurrentSource {
    Embedded,
    Csv,
    None,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Currents {
    pub source: CurrentSource,
    pub path: Option<String>,
}

impl Default for Currents {
    fn default() -> Self {
        Self {
            source: CurrentSource::Embedded,
            path: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Safety {
    /// τ of the safe distance.
    pub tau: f64,
    /// Floor of the safe distance, nm.
    pub d_safe_floor_nm: f64,
    /// t_max of the safety term, minutes.
    pub t_max_min: f64,
}

impl Default for Safety {
    fn default() -> Self {
        Self {
            tau: 4.0,
            d_safe_floor_nm: 0.5,
            t_max_min: 15.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Observation {
    /// Side of the square traffic window centred on the own ship, nm.
    pub window_nm: f64,
    pub pixels: usize,
    /// Rotate the image so the own ship's heading points up (default north-up).
    pub heading_up: bool,
    /// Mark land in the occupancy channel too (beyond the paper: land avoidance).
    pub land_in_occupancy: bool,
    /// How the state's four positions are normalised: `route` (the default) over a square box
    /// around the route (its larger extent plus 1° on each side), so that a nautical mile is
    /// several times larger in the state than over the whole region; `region` over the region.
    pub position_frame: String,
    /// What the state's destination slots carry (beyond the paper unless `absolute`): `waypoint`
    /// (the default, see below); `relative` the direction to
    /// the destination, north and east components of a vector of length
    /// tanh(distance / `destination_scale_nm`), so that steering towards it is a product of two
    /// state pairs and the last miles are resolved; `waypoint` the same towards the next turning
    /// point of a land-avoiding route planned once per scenario (the destination on the last
    /// leg); `absolute` the destination's position in `position_frame`, as in the paper.
    pub destination: String,
    /// Distance scale of the relative destination vector, nm.
    pub destination_scale_nm: f64,
}

impl Default for Observation {
    fn default() -> Self {
        Self {
            window_nm: 10.0,
            pixels: 64,
            heading_up: false,
            land_in_occupancy: true,
            position_frame: "route".into(),
            destination: "waypoint".into(),
            destination_scale_nm: 20.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Episode {
    /// Truncate at the deadline plus this fraction of the window.
    pub overtime_fraction: f64,
    /// Judge arrival by the closest approach of the step's leg to the destination, not only
    /// by the distance at the end of the step: with 10-minute steps a ship covers about
    /// 2 nm, so the paper's end-of-step test against ω_f = 1 nm depends on where the steps
    /// happen to fall. `false` gives the paper's literal test.
    pub arrival_on_leg: bool,
}

impl Default for Episode {
    fn default() -> Self {
        Self {
            overtime_fraction: 0.5,
            arrival_on_leg: true,
        }
    }
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub region: Region,
    pub time: TimeWindow,
    pub route: Route,
    #[serde(default)]
    pub own_ship: OwnShip,
    #[serde(default)]
    pub traffic: Traffic,
    #[serde(default)]
    pub currents: Currents,
    #[serde(default)]
    pub reward: RewardConfig,
    #[serde(default)]
    pub curriculum: Curriculum,
    #[serde(default)]
    pub safety: Safety,
    #[serde(default)]
    pub observation: Observation,
    #[serde(default)]
    pub episode: Episode,
}

/// The three instance cases of SPEC.md section 7 (coordinates are seaway's choice).
const CASES: [(&str, [f64; 2], [f64; 2], f64); 3] = [
    ("case1", [5.60, 78.50], [5.90, 82.20], 21.0),
    ("case2", [6.50, 77.00], [8.50, 84.50], 46.0),
    ("case3", [5.80, 82.30], [5.50, 78.60], 21.0),
];

impl Scenario {
    /// A built-in case (`case1`, `case2`, `case3`).
    pub fn named(name: &str) -> Result<Scenario, ScenarioError> {
        let (n, from, to, window_h) = CASES
            .iter()
            .find(|c| c.0 == name)
            .copied()
            .ok_or_else(|| ScenarioError::Unknown(name.into()))?;
        let s = Scenario {
            name: n.into(),
            region: Region::default(),
            time: TimeWindow {
                start: "2024-02-08T00:00:00Z".into(),
                window_h,
                step_min: 10.0,
            },
            route: Route { from, to },
            own_ship: OwnShip::default(),
            traffic: Traffic::default(),
            currents: Currents::default(),
            reward: RewardConfig::default(),
            curriculum: Curriculum::default(),
            safety: Safety::default(),
            observation: Observation::default(),
            episode: Episode::default(),
        };
        s.validate(n)?;
        Ok(s)
    }

    /// A built-in name, or a TOML file.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if CASES.iter().any(|c| c.0 == name_or_path) {
            return Scenario::named(name_or_path);
        }
        let text = std::fs::read_to_string(name_or_path).map_err(|e| ScenarioError::Parse {
            source_name: name_or_path.into(),
            msg: format!("cannot read: {e}"),
        })?;
        Scenario::from_toml(&text, name_or_path)
    }

    pub fn from_toml(text: &str, source_name: &str) -> Result<Scenario, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            source_name: source_name.into(),
            msg: e.to_string(),
        })?;
        s.validate(source_name)?;
        Ok(s)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario serialises")
    }

    pub fn start_ms(&self) -> UnixMs {
        parse_utc_ms(&self.time.start).expect("validated")
    }
    pub fn deadline_ms(&self) -> UnixMs {
        self.start_ms() + (self.time.window_h * 3.6e6) as i64
    }
    pub fn step_ms(&self) -> i64 {
        (self.time.step_min * 60_000.0) as i64
    }
    pub fn from(&self) -> LatLon {
        LatLon::new(self.route.from[0], self.route.from[1])
    }
    pub fn to(&self) -> LatLon {
        LatLon::new(self.route.to[0], self.route.to[1])
    }

    /// Checks every field a run depends on; the error names the field and says why.
    pub fn validate(&self, source_name: &str) -> Result<(), ScenarioError> {
        let bad = |field: &str, msg: String| {
            Err(ScenarioError::Field {
                source_name: source_name.into(),
                field: field.into(),
                msg,
            })
        };
        let r = &self.region;
        if !(r.lat_min < r.lat_max && r.lon_min < r.lon_max) {
            return bad(
                "region",
                format!(
                    "empty box: lat {}..{}, lon {}..{}",
                    r.lat_min, r.lat_max, r.lon_min, r.lon_max
                ),
            );
        }
        if parse_utc_ms(&self.time.start).is_none() {
            return bad(
                "time.start",
                format!("`{}` is not an ISO 8601 UTC time", self.time.start),
            );
        }
        if !(self.time.window_h > 0.0) {
            return bad(
                "time.window_h",
                format!(
                    "the time window must end after it starts (got {} h)",
                    self.time.window_h
                ),
            );
        }
        if !(self.time.step_min > 0.0 && self.time.step_min <= 60.0) {
            return bad(
                "time.step_min",
                format!("must be in (0, 60] minutes, got {}", self.time.step_min),
            );
        }
        let bbox = r.bbox();
        let land = Land::embedded();
        for (field, p) in [("route.from", self.from()), ("route.to", self.to())] {
            if !bbox.contains(p) {
                return bad(
                    field,
                    format!("({}, {}) is outside the region", p.lat_deg, p.lon_deg),
                );
            }
            if land.contains(p) {
                return bad(field, format!("({}, {}) is on land", p.lat_deg, p.lon_deg));
            }
        }
        let o = &self.own_ship;
        for (field, v) in [
            ("own_ship.loa_m", o.loa_m),
            ("own_ship.beam_m", o.beam_m),
            ("own_ship.gt", o.gt),
        ] {
            if !(v > 0.0) {
                return bad(field, format!("must be positive, got {v}"));
            }
        }
        if !(o.stw_min_kn >= 0.0) {
            return bad(
                "own_ship.stw_min_kn",
                format!("speeds cannot be negative, got {}", o.stw_min_kn),
            );
        }
        if !(o.stw_max_kn > o.stw_min_kn) {
            return bad(
                "own_ship.stw_max_kn",
                format!(
                    "must exceed stw_min_kn ({}), got {}",
                    o.stw_min_kn, o.stw_max_kn
                ),
            );
        }
        if !(o.max_turn_deg > 0.0 && o.max_turn_deg <= 180.0) {
            return bad(
                "own_ship.max_turn_deg",
                format!("must be in (0, 180], got {}", o.max_turn_deg),
            );
        }
        if self.observation.position_frame != "route" && self.observation.position_frame != "region"
        {
            return bad(
                "observation.position_frame",
                format!("`{}`: route or region", self.observation.position_frame),
            );
        }
        if !["waypoint", "relative", "absolute"].contains(&self.observation.destination.as_str()) {
            return bad(
                "observation.destination",
                format!(
                    "`{}`: waypoint, relative or absolute",
                    self.observation.destination
                ),
            );
        }
        if !(self.observation.destination_scale_nm > 0.0) {
            return bad(
                "observation.destination_scale_nm",
                format!(
                    "must be positive, got {}",
                    self.observation.destination_scale_nm
                ),
            );
        }
        if self.traffic.seed_pool == 0 {
            return bad("traffic.seed_pool", "must be at least 1".into());
        }
        if self.traffic.source == TrafficSource::Tracks && self.traffic.path.is_none() {
            return bad(
                "traffic.path",
                "source = \"tracks\" needs a path to a tracks Parquet file".into(),
            );
        }
        if self.currents.source == CurrentSource::Csv && self.currents.path.is_none() {
            return bad(
                "currents.path",
                "source = \"csv\" needs a path to a CSV climatology".into(),
            );
        }
        let c = &self.curriculum;
        if !(c.omega0_nm > 0.0 && c.omega_final_nm > 0.0) {
            return bad("curriculum", "thresholds must be positive".into());
        }
        if !(self.safety.t_max_min > 0.0 && self.safety.tau > 0.0) {
            return bad("safety", "tau and t_max_min must be positive".into());
        }
        if !(self.observation.window_nm > 0.0 && self.observation.pixels >= 8) {
            return bad(
                "observation",
                "window_nm must be positive and pixels at least 8".into(),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "name = \"t\"\n[time]\nstart = \"2024-02-08T00:00:00Z\"\nwindow_h = 21\n[route]\nfrom = [5.6, 78.5]\nto = [5.9, 82.2]\n";

    #[test]
    fn built_in_cases_are_valid_and_round_trip() {
        for n in ["case1", "case2", "case3"] {
            let s = Scenario::named(n).unwrap();
            assert_eq!(Scenario::from_toml(&s.to_toml(), n).unwrap(), s);
        }
        let s = Scenario::from_toml(MINIMAL, "t.toml").unwrap();
        assert_eq!(s.own_ship.loa_m, 190.0);
        assert_eq!(s.deadline_ms() - s.start_ms(), 21 * 3_600_000);
    }

    #[test]
    fn bad_scenarios_name_the_field() {
        let err = |text: String| {
            Scenario::from_toml(&text, "bad.toml")
                .unwrap_err()
                .to_string()
        };
        assert!(err(format!("{MINIMAL}colour = 1\n")).contains("unknown field `colour`"));
        let on_land = MINIMAL.replace("from = [5.6, 78.5]", "from = [7.5, 80.7]");
        assert_eq!(
            err(on_land),
            "bad.toml: field `route.from`: (7.5, 80.7) is on land"
        );
        let outside = MINIMAL.replace("to = [5.9, 82.2]", "to = [12.0, 82.2]");
        assert!(err(outside).contains("field `route.to`: (12, 82.2) is outside the region"));
        let inverted = MINIMAL.replace("window_h = 21", "window_h = -3");
        assert!(err(inverted)
            .contains("field `time.window_h`: the time window must end after it starts"));
        let negative = format!("{MINIMAL}[own_ship]\nstw_min_kn = -2.0\n");
        assert!(err(negative).contains("field `own_ship.stw_min_kn`: speeds cannot be negative"));
        let unknown_ship = format!("{MINIMAL}[own_ship]\nwidth = 3\n");
        assert!(err(unknown_ship).contains("unknown field `width`"));
    }
}
