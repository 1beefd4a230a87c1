//! Scalar conversion of parameter structs: `params.cast::<f32>()` turns the
//! host's `f64` parameters into the controller's `f32` ones (and back),
//! field by field through [`nalgebra::convert`]. Offline.
//!
//! ```
//! use delta_core::dynamics::DeltaModel;
//!
//! let host = DeltaModel::<f64>::default();
//! let device: DeltaModel<f32> = host.cast::<f32>();
//! assert_eq!(device.geometry.rod_m, 0.087_f32);
//! assert_eq!(device.cast::<f64>().geometry.rod_m, f64::from(0.087_f32));
//! ```

use nalgebra::Vector3;

use crate::Real;

/// Truncation to `i32` in the scalar's own precision: `x as i32` (toward
/// zero, saturating at the i32 range, NaN → 0). For `f32` this avoids the
/// detour through `f64` that `to_subset()` takes, a software conversion on
/// the Cortex-M4F; the result is the same (every f32 is exact in f64).
/// Control tick.
pub trait TruncateI32: Copy {
    /// `self as i32`.
    fn truncate_i32(self) -> i32;
}

impl TruncateI32 for f32 {
    #[inline]
    fn truncate_i32(self) -> i32 {
        self as i32
    }
}

impl TruncateI32 for f64 {
    #[inline]
    fn truncate_i32(self) -> i32 {
        self as i32
    }
}

/// A value whose scalars convert to `U` (see the module documentation).
pub trait Cast<U> {
    /// The same value with scalar `U`.
    type Output;
    /// Converts every scalar with [`nalgebra::convert`].
    fn cast_to(&self) -> Self::Output;
}

impl<U: Real> Cast<U> for f32 {
    type Output = U;
    fn cast_to(&self) -> U {
        // Exact through f64, every real field is a superset of f64.
        nalgebra::convert(f64::from(*self))
    }
}

impl<U: Real> Cast<U> for f64 {
    type Output = U;
    fn cast_to(&self) -> U {
        nalgebra::convert(*self)
    }
}

impl<U, X: Cast<U>, const N: usize> Cast<U> for [X; N] {
    type Output = [X::Output; N];
    fn cast_to(&self) -> Self::Output {
        self.each_ref().map(|x| x.cast_to())
    }
}

impl<U, X: Cast<U>> Cast<U> for Option<X> {
    type Output = Option<X::Output>;
    fn cast_to(&self) -> Self::Output {
        self.as_ref().map(|x| x.cast_to())
    }
}

impl<U: Real, T: Real + Cast<U, Output = U>> Cast<U> for Vector3<T> {
    type Output = Vector3<U>;
    fn cast_to(&self) -> Vector3<U> {
        self.map(|v| v.cast_to())
    }
}

/// Scalar-free field types convert to themselves.
macro_rules! cast_identity {
    ($($t:ty),*) => {$(
        impl<U> Cast<U> for $t {
            type Output = $t;
            fn cast_to(&self) -> $t {
                *self
            }
        }
    )*};
}

cast_identity!(bool, u8, u16, u32, i16, i32);

/// Implements [`Cast`] and an inherent `cast::<U>()` for a struct generic
/// over its scalar `T`, field by field.
#[macro_export]
#[doc(hidden)]
macro_rules! impl_cast {
    ($ty:ident { $($field:ident),* $(,)? }) => {
        impl<T: $crate::Real + $crate::cast::Cast<U, Output = U>, U: $crate::Real> $crate::cast::Cast<U> for $ty<T> {
            type Output = $ty<U>;
            fn cast_to(&self) -> $ty<U> {
                $ty { $($field: $crate::cast::Cast::<U>::cast_to(&self.$field),)* }
            }
        }

        impl<T: $crate::Real> $ty<T> {
            /// The same parameters with scalar `U` (field by field,
            /// [`nalgebra::convert`]). Offline.
            pub fn cast<U: $crate::Real>(&self) -> $ty<U>
            where
                T: $crate::cast::Cast<U, Output = U>,
            {
                $crate::cast::Cast::<U>::cast_to(self)
            }
        }
    };
}
