//! Kernels compiled twice: for the baseline x86-64 the crate builds for (SSE2), and for AVX2,
//! chosen at run time. The kernels are elementwise loops with separate multiplies and adds,
//! never fused, and no sums across lanes: the same operations in the same order at either
//! width, so a result is bit for bit the same on a machine with AVX2 and one without.

/// `wide! { fn name(args) -> R { body } }` defines `name`, which runs `body` compiled with AVX2
/// where the CPU has it and as built otherwise.
macro_rules! wide {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($a:ident: $t:ty),* $(,)?) $(-> $r:ty)? $body:block) => {
        $(#[$m])*
        $vis fn $name($($a: $t),*) $(-> $r)? {
            #[inline(always)]
            fn imp($($a: $t),*) $(-> $r)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($a: $t),*) $(-> $r)? {
                    imp($($a),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2, the one feature `avx2` was compiled for.
                    return unsafe { avx2($($a),*) };
                }
            }
            imp($($a),*)
        }
    };
}
pub(crate) use wide;

/// `out[i] += a[i] · b[i]`.
#[inline(always)]
pub(crate) fn mul_add(out: &mut [f32], a: &[f32], b: &[f32]) {
    for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
        *o += x * y;
    }
}
