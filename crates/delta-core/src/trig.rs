//! Sine and cosine for the control tick, computed in the scalar's own
//! precision.
//!
//! The Cortex-M4F has a single-precision FPU only, and `libm`'s `sinf`/`cosf`
//! (the ports of musl's) reduce the argument and evaluate their polynomials
//! in **double** precision, i.e. in software on the MCU: on the emulated
//! M4F one `sinf` cost about 1,900 instructions, 87 % of a control tick.
//! [`Trig`] gives every scalar a `sincos` that stays in its precision:
//!
//! * `f32`: [`sin_cos_f32`], Cody–Waite reduction by π/2 with a three-part
//!   constant (every product exact for |x| < 2¹⁶·π/2) and the minimax
//!   polynomials of Cephes' `sinf`/`cosf` on [−π/4, π/4]; only f32 adds,
//!   multiplies and one f32 → i32 conversion, so the firmware and the host
//!   compute the same bits. Measured against the f64 reference
//!   (`tests/trig.rs`): at most 1.2·10⁻⁷ absolute (≤ 2 ulp of the result's
//!   magnitude near ±1) for |x| ≤ 8192 rad; the error grows
//!   linearly beyond (the reduction constant's residual, 1.7·10⁻¹⁵·|x|),
//!   which no joint angle comes near. NaN and ±∞ give NaN.
//! * `f64`: `libm`'s `sin`/`cos` (through [`nalgebra::ComplexField`]),
//!   which are double precision anyway.
//!
//! The other functions of the tick (`atan2f`, `acosf`, `asinf`, `sqrtf`,
//! `expf`, `coshf`, `roundf` of the `libm` crate) are single precision
//! throughout (checked in their sources, and in the firmware's disassembly:
//! no `__aeabi_d*` call is reachable from the tick), so they stay.

/// Scalars with a `sincos` in their own precision (see the module
/// documentation) and a hardware square root. Implemented for `f32` and
/// `f64`.
pub trait Trig: Copy {
    /// (sin x, cos x), x in radians.
    fn sincos(self) -> (Self, Self);

    /// √x, correctly rounded (IEEE 754), as `RealField::sqrt` gives it: the
    /// same bits on every target for every x ≥ 0 (a negative x or NaN
    /// gives NaN). On a hard-float Arm target (the Cortex-M4F) f32 uses the
    /// FPU's `VSQRT.F32` ([`sqrt_f32`]): `libm`'s `sqrtf`, which
    /// `nalgebra` calls in `no_std`, has no Arm path and computes the root
    /// with integer arithmetic (about 55 instructions instead of one).
    fn sqrt_rn(self) -> Self;
}

impl Trig for f32 {
    #[inline]
    fn sincos(self) -> (f32, f32) {
        sin_cos_f32(self)
    }

    #[inline]
    fn sqrt_rn(self) -> f32 {
        sqrt_f32(self)
    }
}

/// √x in f32, correctly rounded: `VSQRT.F32` on a hard-float Arm target,
/// `libm`'s `sqrtf` (correctly rounded too, SSE's `sqrtss` on x86-64)
/// elsewhere, so the firmware and the host compute the same bits. Control
/// tick.
///
/// ```
/// use delta_core::trig::sqrt_f32;
///
/// assert_eq!(sqrt_f32(2.0), 2.0f32.sqrt());
/// assert_eq!(sqrt_f32(0.0), 0.0);
/// assert!(sqrt_f32(-1.0).is_nan());
/// ```
#[inline]
pub fn sqrt_f32(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        let mut bits = x.to_bits();
        // SAFETY: the three instructions read and write `bits`' register
        // and s15 (declared clobbered) and nothing else: no memory, no
        // stack, no flags the compiler relies on (VSQRT may set FPSCR's
        // cumulative exception bits, which nothing reads). Every
        // hard-float (eabihf) Arm target has a VFP unit, and every VFP
        // version has VSQRT.F32. (Through a core register: Rust's `sreg`
        // operands need the double-precision `vfp2` feature, which the
        // M4F's single-precision FPU lacks.)
        #[allow(unsafe_code)]
        unsafe {
            core::arch::asm!(
                "vmov s15, {0}",
                "vsqrt.f32 s15, s15",
                "vmov {0}, s15",
                inout(reg) bits,
                out("s15") _,
                options(pure, nomem, nostack),
            );
        }
        f32::from_bits(bits)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        nalgebra::ComplexField::sqrt(x)
    }
}

impl Trig for f64 {
    #[inline]
    fn sincos(self) -> (f64, f64) {
        nalgebra::ComplexField::sin_cos(self)
    }

    #[inline]
    fn sqrt_rn(self) -> f64 {
        nalgebra::ComplexField::sqrt(self)
    }
}

/// (sin x, cos x) of `x_rad` in the scalar's precision ([`Trig`]). Control
/// tick.
///
/// ```
/// use delta_core::trig::sin_cos;
///
/// let (s, c) = sin_cos(0.5f32);
/// assert!((s - 0.5f64.sin() as f32).abs() <= 6e-8);
/// assert!((c - 0.5f64.cos() as f32).abs() <= 6e-8);
/// assert!(sin_cos(f32::NAN).0.is_nan());
/// ```
#[inline]
pub fn sin_cos<T: Trig>(x_rad: T) -> (T, T) {
    x_rad.sincos()
}

/// 2/π.
const FRAC_2_PI: f32 = core::f32::consts::FRAC_2_PI;
/// π/2 = PIO2_1 + PIO2_2 + PIO2_3 (Cephes' DP1..DP3 doubled): PIO2_1 and
/// PIO2_2 have few significant bits, so k·PIO2_1 and k·PIO2_2 are exact
/// for |k| < 2¹⁶.
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_513e-4;
const PIO2_3: f32 = 7.549_79e-8;

/// sin r on |r| ≤ π/4 (Cephes `sinf`): r + r³ P(r²).
#[inline]
fn sin_kernel(r: f32, r2: f32) -> f32 {
    let p = (-1.951_529_6e-4 * r2 + 8.332_161e-3) * r2 - 1.666_665_5e-1;
    r + r * r2 * p
}

/// cos r on |r| ≤ π/4 (Cephes `cosf`): 1 − r²/2 + r⁴ Q(r²).
#[inline]
fn cos_kernel(r2: f32) -> f32 {
    let q = (2.443_315_7e-5 * r2 - 1.388_731_6e-3) * r2 + 4.166_664_6e-2;
    1.0 - 0.5 * r2 + r2 * r2 * q
}

/// (sin x, cos x) in f32 arithmetic only (see the module documentation for
/// the method and the accuracy). Control tick: about 40 instructions on a
/// Cortex-M4F.
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    // k = round(x · 2/π), saturating (|x| that large has lost all meaning).
    let t = x * FRAC_2_PI;
    let k = if t >= 0.0 {
        (t + 0.5) as i32
    } else {
        (t - 0.5) as i32
    };
    let kf = k as f32;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let r2 = r * r;
    let s = sin_kernel(r, r2);
    let c = cos_kernel(r2);
    // x = k π/2 + r: rotate (sin r, cos r) by k quarter turns.
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadrants_and_special_values() {
        assert_eq!(sin_cos_f32(0.0), (0.0, 1.0));
        let (s, c) = sin_cos_f32(core::f32::consts::FRAC_PI_2);
        assert!((s - 1.0).abs() < 1e-7 && c.abs() < 1e-7);
        let (s, c) = sin_cos_f32(-core::f32::consts::PI);
        assert!(s.abs() < 1e-7 && (c + 1.0).abs() < 1e-7);
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (s, c) = sin_cos_f32(bad);
            assert!(s.is_nan() && c.is_nan());
        }
        // Odd and even symmetry hold exactly (the reduction is symmetric).
        for x in [0.3f32, 1.2, 2.9, 4.4, 100.0] {
            let (s, c) = sin_cos_f32(x);
            let (sn, cn) = sin_cos_f32(-x);
            assert_eq!((s, c), (-sn, cn), "{x}");
        }
    }
}
