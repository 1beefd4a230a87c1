//! The local model: a small scene of rigid primitives (planes, spheres,
//! boxes), each with a contact stiffness, damping and Coulomb friction, that
//! the device renders at its own loop rate while a slower host updates it
//! (the intermediate-representation idea: the host sends the geometry near
//! the tool, the device closes the fast contact loop).
//!
//! Contact model of one object, at the platform position x and velocity ẋ
//! (base frame, SI): the penetration depth d ≥ 0 and the outward unit normal
//! n̂ of the nearest surface point give
//!
//! ```text
//! F_n = max(0, K d − B ẋ·n̂)                       (unilateral: never pulls)
//! v_t = ẋ − (ẋ·n̂) n̂
//! F   = F_n n̂ − μ F_n v_t / sqrt(|v_t|² + v_s²)     (smoothed Coulomb friction)
//! ```
//!
//! with K = [`Material::stiffness_n_per_m`], B = [`Material::damping_n_s_per_m`],
//! μ = [`Material::friction`] and v_s = [`FRICTION_SMOOTHING_M_PER_S`]. The
//! forces of all objects add. Control tick: fixed size, no allocation, no
//! panics; one square root per object in contact.
//!
//! ```
//! use delta_core::nalgebra::Vector3;
//! use delta_core::scene::{Material, Object, Scene, Shape};
//!
//! // A floor at z = 0.08 m, 1000 N/m, no damping or friction.
//! let floor = Object {
//!     shape: Shape::Plane { point_m: [0.0, 0.0, 0.08], normal: [0.0, 0.0, 1.0] },
//!     material: Material { stiffness_n_per_m: 1000.0, damping_n_s_per_m: 0.0, friction: 0.0 },
//! };
//! let mut scene = Scene::<f64>::empty();
//! scene.push(floor).unwrap();
//! // 2 mm below the floor: pushed up with 2 N.
//! let f = scene.force_n(&Vector3::new(0.0, 0.0, 0.078), &Vector3::zeros());
//! assert!((f.z - 2.0).abs() < 1e-9 && f.x == 0.0 && f.y == 0.0);
//! // Above it: free space.
//! assert_eq!(scene.force_n(&Vector3::new(0.0, 0.0, 0.09), &Vector3::zeros()), Vector3::zeros());
//! ```

use core::fmt;

use nalgebra::{ComplexField, Vector3};

use crate::validate::{self, Invalid, Requirement};
use crate::{real, Real};

/// Objects a [`Scene`] holds at most.
pub const MAX_OBJECTS: usize = 8;

/// v_s: tangential speed below which the Coulomb friction is smoothed
/// (1 mm/s), m/s: at v_t = v_s it gives 71 % of μ F_n, at 10 v_s 99.5 %.
pub const FRICTION_SMOOTHING_M_PER_S: f64 = 1.0e-3;

/// Surface properties of an object.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Material<T> {
    /// K: contact stiffness, N/m (≥ 0).
    pub stiffness_n_per_m: T,
    /// B: contact damping along the normal, N·s/m (≥ 0; acts only in
    /// contact and never makes the force pull).
    pub damping_n_s_per_m: T,
    /// μ: Coulomb friction coefficient of the surface, dimensionless (≥ 0).
    pub friction: T,
}

/// The geometry of an object (base frame, m). The solid is what the tool
/// cannot enter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Shape<T> {
    /// The half-space behind a plane through `point_m` with the outward
    /// normal `normal` (any non-zero length; normalised by
    /// [`Object::validated`]): contact when (x − p)·n̂ < 0.
    Plane {
        /// A point of the plane, m.
        point_m: [T; 3],
        /// Outward normal (pointing to free space).
        normal: [T; 3],
    },
    /// A solid sphere: contact when |x − c| < r; pushes out radially.
    Sphere {
        /// Centre, m.
        centre_m: [T; 3],
        /// Radius, m (> 0).
        radius_m: T,
    },
    /// A solid axis-aligned box: contact when inside; pushes out through
    /// the nearest face.
    Box {
        /// Centre, m.
        centre_m: [T; 3],
        /// Half the edge lengths along X, Y, Z, m (> 0).
        half_extents_m: [T; 3],
    },
}

/// One primitive with its material.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Object<T> {
    /// Where the solid is.
    pub shape: Shape<T>,
    /// How its surface feels.
    pub material: Material<T>,
}

/// Why an object or a scene was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum SceneError {
    /// A field of an object is out of range; named.
    Invalid(Invalid),
    /// The scene already holds [`MAX_OBJECTS`] objects.
    Full,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Invalid(e) => write!(f, "scene object: {e}"),
            Self::Full => write!(f, "scene full: at most {MAX_OBJECTS} objects"),
        }
    }
}

impl core::error::Error for SceneError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Invalid(e) => Some(e),
            Self::Full => None,
        }
    }
}

impl From<Invalid> for SceneError {
    fn from(e: Invalid) -> Self {
        Self::Invalid(e)
    }
}

fn finite_array<T: Real>(field: &'static str, v: &[T; 3]) -> Result<Vector3<T>, Invalid> {
    validate::finite3(field, &Vector3::from(*v))
}

impl<T: Real> Material<T> {
    /// Checks that every coefficient is finite and ≥ 0.
    pub fn validate(&self) -> Result<(), Invalid> {
        validate::non_negative("stiffness_n_per_m", self.stiffness_n_per_m)?;
        validate::non_negative("damping_n_s_per_m", self.damping_n_s_per_m)?;
        validate::non_negative("friction", self.friction)?;
        Ok(())
    }
}

impl<T: Real> Object<T> {
    /// The object checked (finite coordinates, positive sizes, a non-zero
    /// normal, a valid material) with its plane normal normalised. When
    /// uploaded, not in the tick.
    pub fn validated(&self) -> Result<Self, SceneError> {
        self.material.validate()?;
        let shape = match self.shape {
            Shape::Plane { point_m, normal } => {
                finite_array("point_m", &point_m)?;
                let n = finite_array("normal", &normal)?;
                let len = n.norm();
                if !(len > T::zero() && len.is_finite()) {
                    return Err(Invalid::new("normal", Requirement::Positive).into());
                }
                let n = n / len;
                Shape::Plane {
                    point_m,
                    normal: [n.x, n.y, n.z],
                }
            }
            Shape::Sphere { centre_m, radius_m } => {
                finite_array("centre_m", &centre_m)?;
                validate::positive("radius_m", radius_m)?;
                self.shape
            }
            Shape::Box {
                centre_m,
                half_extents_m,
            } => {
                finite_array("centre_m", &centre_m)?;
                for h in half_extents_m {
                    validate::positive("half_extents_m", h)?;
                }
                self.shape
            }
        };
        Ok(Self {
            shape,
            material: self.material,
        })
    }

    /// Penetration depth d ≥ 0 (m) and outward unit normal n̂ at `x_m`,
    /// `None` in free space (d = 0). For a validated object. Control tick.
    pub fn contact(&self, x_m: &Vector3<T>) -> Option<(T, Vector3<T>)> {
        match self.shape {
            Shape::Plane { point_m, normal } => {
                let n = Vector3::from(normal);
                let s = (x_m - Vector3::from(point_m)).dot(&n);
                (s < T::zero()).then(|| (-s, n))
            }
            Shape::Sphere { centre_m, radius_m } => {
                let r = x_m - Vector3::from(centre_m);
                let dist = r.norm();
                if dist >= radius_m {
                    return None;
                }
                // At the very centre every direction is as near: push up.
                let n = if dist > T::zero() { r / dist } else { Vector3::z() };
                Some((radius_m - dist, n))
            }
            Shape::Box {
                centre_m,
                half_extents_m,
            } => {
                let r = x_m - Vector3::from(centre_m);
                let mut best: Option<(T, Vector3<T>)> = None;
                for (axis, h) in half_extents_m.iter().enumerate() {
                    let depth = *h - ComplexField::abs(r[axis]);
                    if depth <= T::zero() {
                        return None;
                    }
                    if best.map_or(true, |(d, _)| depth < d) {
                        let mut n = Vector3::zeros();
                        n[axis] = if r[axis] >= T::zero() { T::one() } else { -T::one() };
                        best = Some((depth, n));
                    }
                }
                best
            }
        }
    }

    /// The contact force of this object on the tool at (x, ẋ), N (see the
    /// module documentation). Control tick.
    pub fn force_n(&self, x_m: &Vector3<T>, x_dot_m_per_s: &Vector3<T>) -> Vector3<T> {
        let Some((depth, n)) = self.contact(x_m) else {
            return Vector3::zeros();
        };
        let m = &self.material;
        let v_n = x_dot_m_per_s.dot(&n);
        let f_n = m.stiffness_n_per_m * depth - m.damping_n_s_per_m * v_n;
        if !(f_n > T::zero()) {
            return Vector3::zeros();
        }
        let mut f = n * f_n;
        if m.friction > T::zero() {
            let v_t = x_dot_m_per_s - n * v_n;
            let vs = real::<T>(FRICTION_SMOOTHING_M_PER_S);
            let scale = (v_t.norm_squared() + vs * vs).sqrt_rn();
            f -= v_t * (m.friction * f_n / scale);
        }
        f
    }
}

/// Up to [`MAX_OBJECTS`] validated objects (fixed size, no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene<T> {
    objects: [Option<Object<T>>; MAX_OBJECTS],
    len: usize,
}

impl<T: Real> Default for Scene<T> {
    fn default() -> Self {
        Self::empty()
    }
}

impl<T: Real> Scene<T> {
    /// No objects: free space everywhere.
    pub fn empty() -> Self {
        Self {
            objects: [None; MAX_OBJECTS],
            len: 0,
        }
    }

    /// Adds `object` after validating it (normal normalised).
    pub fn push(&mut self, object: Object<T>) -> Result<(), SceneError> {
        let valid = object.validated()?;
        let slot = self.objects.get_mut(self.len).ok_or(SceneError::Full)?;
        *slot = Some(valid);
        self.len += 1;
        Ok(())
    }

    /// Number of objects.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the scene holds no object.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The objects, in order.
    pub fn objects(&self) -> impl Iterator<Item = &Object<T>> {
        self.objects.iter().flatten()
    }

    /// The sum of every object's contact force at (x, ẋ), N. Control tick.
    pub fn force_n(&self, x_m: &Vector3<T>, x_dot_m_per_s: &Vector3<T>) -> Vector3<T> {
        self.objects()
            .fold(Vector3::zeros(), |f, o| f + o.force_n(x_m, x_dot_m_per_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mat(k: f64, b: f64, mu: f64) -> Material<f64> {
        Material {
            stiffness_n_per_m: k,
            damping_n_s_per_m: b,
            friction: mu,
        }
    }

    #[test]
    fn sphere_pushes_out_radially_and_box_through_the_nearest_face() {
        let globe = Object {
            shape: Shape::Sphere {
                centre_m: [0.0, 0.0, 0.07],
                radius_m: 0.012,
            },
            material: mat(500.0, 0.0, 0.0),
        };
        let f = globe.force_n(&Vector3::new(0.0, 0.01, 0.07), &Vector3::zeros());
        assert!((f - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12, "{f}");
        assert_eq!(
            globe.force_n(&Vector3::new(0.0, 0.013, 0.07), &Vector3::zeros()),
            Vector3::zeros()
        );
        let block = Object {
            shape: Shape::Box {
                centre_m: [0.0; 3],
                half_extents_m: [0.01, 0.02, 0.03],
            },
            material: mat(100.0, 0.0, 0.0),
        };
        // Nearest face: +X, 2 mm in.
        let f = block.force_n(&Vector3::new(0.008, 0.0, 0.0), &Vector3::zeros());
        assert!((f - Vector3::new(0.2, 0.0, 0.0)).norm() < 1e-12, "{f}");
        let f = block.force_n(&Vector3::new(0.0, -0.019, 0.0), &Vector3::zeros());
        assert!((f - Vector3::new(0.0, -0.1, 0.0)).norm() < 1e-12, "{f}");
        assert_eq!(
            block.force_n(&Vector3::new(0.011, 0.0, 0.0), &Vector3::zeros()),
            Vector3::zeros()
        );
    }

    #[test]
    fn damping_never_pulls_and_friction_opposes_sliding() {
        let floor = Object {
            shape: Shape::Plane {
                point_m: [0.0; 3],
                normal: [0.0, 0.0, 2.0],
            },
            material: mat(1000.0, 10.0, 0.5),
        }
        .validated()
        .unwrap();
        // Leaving the surface fast: K d − B v < 0 → no force at all.
        let f = floor.force_n(&Vector3::new(0.0, 0.0, -0.001), &Vector3::new(0.0, 0.0, 1.0));
        assert_eq!(f, Vector3::zeros());
        // Sliding along +X at 0.1 m/s, 1 mm deep: F_n = 1 N, friction ≈ −0.5 N.
        let f = floor.force_n(&Vector3::new(0.0, 0.0, -0.001), &Vector3::new(0.1, 0.0, 0.0));
        assert!((f.z - 1.0).abs() < 1e-12);
        assert!((f.x + 0.5 * 0.1 / (0.01f64 + 1e-6).sqrt()).abs() < 1e-12, "{f}");
        assert_eq!(f.y, 0.0);
    }

    #[test]
    fn invalid_objects_are_named_and_the_scene_is_bounded() {
        let bad = Object {
            shape: Shape::Plane {
                point_m: [0.0; 3],
                normal: [0.0; 3],
            },
            material: mat(1.0, 0.0, 0.0),
        };
        assert_eq!(
            bad.validated(),
            Err(SceneError::Invalid(Invalid::new("normal", Requirement::Positive)))
        );
        let neg = Object {
            shape: Shape::Sphere {
                centre_m: [0.0; 3],
                radius_m: 0.01,
            },
            material: mat(-1.0, 0.0, 0.0),
        };
        assert!(matches!(
            neg.validated(),
            Err(SceneError::Invalid(Invalid {
                field: "stiffness_n_per_m",
                ..
            }))
        ));
        let nan = Object {
            shape: Shape::Sphere {
                centre_m: [f64::NAN, 0.0, 0.0],
                radius_m: 0.01,
            },
            material: mat(1.0, 0.0, 0.0),
        };
        assert!(nan.validated().is_err());
        let mut s = Scene::empty();
        let ok = Object {
            shape: Shape::Sphere {
                centre_m: [0.0; 3],
                radius_m: 0.01,
            },
            material: mat(1.0, 0.0, 0.0),
        };
        for _ in 0..MAX_OBJECTS {
            s.push(ok).unwrap();
        }
        assert_eq!(s.push(ok), Err(SceneError::Full));
        assert_eq!(s.len(), MAX_OBJECTS);
        // Forces add.
        let f = s.force_n(&Vector3::new(0.005, 0.0, 0.0), &Vector3::zeros());
        assert!((f.x - MAX_OBJECTS as f64 * 0.005).abs() < 1e-12);
    }
}
