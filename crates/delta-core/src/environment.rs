//! Virtual environments of the haptic display (dissertation chapter 5 and
//! sections 7.1-7.3, Figure 40).
//!
//! Two families:
//! * **Impedance environments** ([`Environment`]): position x (m) and velocity
//!   ẋ (m/s) of the platform centre in the base frame in, a task-space
//!   "effort" vector out, `E = −(K x̃ + C ẋ)` while in contact (5.1.7),
//!   (7.1.1). Its unit is whatever the stiffness and damping are expressed
//!   in: with K in N/m and C in N·s/m it is a force (N) to be mapped to joint
//!   torques by Γ = Jᵀ E (5.1.6); with the dissertation's section 7.1 gains
//!   (K = 8·10⁴ V/m, C = 4000 V·s/m) it is a voltage vector mapped to the
//!   motor voltages by Jᵀ (see ERRATA). Parameter fields are therefore named
//!   `stiffness_per_m` (effort/m) and `damping_s_per_m` (effort·s/m).
//!   Primitives: [`HalfSpace`], [`Sphere`]; compositions: [`Scene`] (fixed
//!   capacity, no allocation) and the dissertation's two walls
//!   [`WallScene`].
//! * **Admittance environment** ([`VirtualMass`], section 7.2): the measured
//!   force (N) drives a virtual mass-spring-damper whose position is the
//!   reference of the position loop; and the force-control environment of
//!   section 7.3 ([`VirtualMassParams::reference_force`]).
//!
//! # The scene of Figure 40
//!
//! A horizontal wall in the plane z = 0.086 m and a vertical wall in the plane
//! y = 0.01 m meet at a right angle. Free space is **z > 0.086 m and
//! y < 0.01 m**: the case table of 7.1 calls `Z > 0.086 e Y < 0.01`
//! "movimentação livre" (the text prints 0.86 for 0.086), the platform starts
//! at (0, 0, 0.091) m, a −0.7 N force along Z brings it onto the horizontal
//! wall at 0.14 s and a +0.5 N force along Y then onto the vertical wall at
//! 0.86 s. So the horizontal wall's outward normal is +Z (it pushes the
//! platform up) and the vertical wall's is −Y. The boundary belongs to the
//! wall (`Z ≤ 0.086`, `Y ≥ 0.01` are contact cases).
//!
//! Every `evaluate`/`step` here is allocation-free and bounded: control tick.
//!
//! ```
//! use delta_core::environment::{Environment, WallCase, WallScene};
//! use delta_core::nalgebra::Vector3;
//!
//! let walls = WallScene::<f64>::dissertation();
//! let r = walls.evaluate(&Vector3::new(0.0, 0.0, 0.085), &Vector3::zeros());
//! assert_eq!(WallCase::from_mask(r.contact_mask), WallCase::Horizontal);
//! assert!((r.effort.z - 80.0).abs() < 1e-9); // K·1 mm = 80 V, pushing up
//! ```

use core::fmt;

use crate::validate::{self, Invalid};
use crate::Real;
use nalgebra::Vector3;

use crate::real;

/// Largest capacity of a [`Scene`] (the contact mask is a `u32`).
pub const MAX_PRIMITIVES: usize = 32;

/// Why environment parameters were rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EnvironmentError {
    /// A parameter is NaN, infinite or out of range; the field is named.
    Invalid(Invalid),
    /// A half-space normal has zero length.
    ZeroNormal,
    /// The lower wall of an axis is not below its upper wall, so the axis has
    /// no free space.
    WallsCrossed,
    /// The [`Scene`] is full.
    SceneFull,
}

impl fmt::Display for EnvironmentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Invalid(e) => write!(f, "environment: {e}"),
            Self::ZeroNormal => write!(f, "environment: a half-space normal has zero length"),
            Self::WallsCrossed => write!(f, "environment: lower_m must be below upper_m"),
            Self::SceneFull => write!(f, "environment: the scene is full"),
        }
    }
}

impl core::error::Error for EnvironmentError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Invalid(e) => Some(e),
            _ => None,
        }
    }
}

/// `a > b`, false when either is NaN (spelled as a call so that negations
/// read as "not greater", NaN included).
fn gt<T: Real>(a: T, b: T) -> bool {
    a > b
}

fn non_negative<T: Real>(value: T, name: &'static str) -> Result<(), EnvironmentError> {
    validate::non_negative(name, value)
        .map(|_| ())
        .map_err(EnvironmentError::Invalid)
}

fn positive<T: Real>(value: T, name: &'static str) -> Result<(), EnvironmentError> {
    validate::positive(name, value)
        .map(|_| ())
        .map_err(EnvironmentError::Invalid)
}

fn finite3<T: Real>(v: &Vector3<T>, name: &'static str) -> Result<(), EnvironmentError> {
    validate::finite3(name, v)
        .map(|_| ())
        .map_err(EnvironmentError::Invalid)
}

/// Geometry of one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact<T> {
    /// Penetration depth, m (≥ 0).
    pub depth_m: T,
    /// Unit surface normal pointing into free space (the direction the
    /// stiffness pushes).
    pub normal: Vector3<T>,
}

/// What an [`Environment`] returns for one platform state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response<T> {
    /// Task-space effort on the platform, base frame (N, or V for the
    /// dissertation's impedance gains; see the module docs).
    pub effort: Vector3<T>,
    /// Bit i is set when primitive i is in contact (bit 0 for a single
    /// primitive; for [`WallScene`] bit 0 is the horizontal and bit 1 the
    /// vertical wall).
    pub contact_mask: u32,
    /// Largest penetration depth among the contacts, m (0 when free).
    pub max_depth_m: T,
}

impl<T: Real> Response<T> {
    /// No contact, zero effort.
    pub fn free() -> Self {
        Self {
            effort: Vector3::zeros(),
            contact_mask: 0,
            max_depth_m: T::zero(),
        }
    }

    /// Whether primitive `index` is in contact.
    pub fn in_contact(&self, index: usize) -> bool {
        index < MAX_PRIMITIVES && self.contact_mask & (1u32 << index) != 0
    }

    /// Whether anything is in contact.
    pub fn any_contact(&self) -> bool {
        self.contact_mask != 0
    }
}

/// An impedance-type virtual environment evaluated in task space.
pub trait Environment<T: Real> {
    /// Effort and contact state for platform position `position_m` (m, base
    /// frame) and velocity `velocity_m_per_s` (m/s). Control tick.
    fn evaluate(&self, position_m: &Vector3<T>, velocity_m_per_s: &Vector3<T>) -> Response<T>;
}

/// Spring-damper law shared by the primitives: normal effort
/// f_n = K d − C (ẋ·n), clamped at 0 when `unilateral`, applied along n.
fn contact_effort<T: Real>(
    contact: &Contact<T>,
    velocity_m_per_s: &Vector3<T>,
    stiffness_per_m: T,
    damping_s_per_m: T,
    unilateral: bool,
) -> Vector3<T> {
    let vn = velocity_m_per_s.dot(&contact.normal);
    let mut fn_ = stiffness_per_m * contact.depth_m - damping_s_per_m * vn;
    if unilateral && !gt(fn_, T::zero()) {
        fn_ = T::zero();
    }
    contact.normal * fn_
}

fn single_response<T: Real>(contact: Option<Contact<T>>, effort: Vector3<T>) -> Response<T> {
    match contact {
        Some(c) => Response {
            effort,
            contact_mask: 1,
            max_depth_m: c.depth_m,
        },
        None => Response::free(),
    }
}

/// A wall: the half-space behind a plane through `point_m` with normal
/// `normal` pointing into free space.
///
/// Contact when (x − p)·n̂ ≤ 0; depth d = −(x − p)·n̂; effort
/// `(K d − C ẋ·n̂) n̂` while in contact, zero outside (7.1.1): for the
/// horizontal wall of 7.1 (n̂ = +Z, p_z = 0.086) this is
/// E_z = −K (Z − 0.086) − C Ż. With `unilateral` the normal effort is
/// clamped at zero, so the damping term can only resist penetration and
/// never pulls a platform that is leaving the wall back into it ("sticky"
/// wall); with `unilateral = false` the law is the dissertation's linear one,
/// where C ẋ also acts while leaving (differences appear only while the
/// platform moves out faster than K d / C).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "T: nalgebra::Scalar + serde::Serialize",
        deserialize = "T: Real + serde::Deserialize<'de>"
    ))
)]
pub struct HalfSpace<T> {
    /// Normal pointing into free space (normalised on use; must be non-zero).
    pub normal: Vector3<T>,
    /// A point of the boundary plane, m.
    pub point_m: Vector3<T>,
    /// K: stiffness, effort unit per m (N/m, or V/m in section 7.1).
    pub stiffness_per_m: T,
    /// C: damping, effort unit · s/m (N·s/m, or V·s/m in section 7.1).
    pub damping_s_per_m: T,
    /// Clamp the normal effort at zero (no pulling); see the type docs.
    pub unilateral: bool,
}

impl<T: Real> Default for HalfSpace<T> {
    /// The horizontal wall of section 7.1: z ≤ 0.086 m is solid, K = 8·10⁴ V/m,
    /// C = 4000 V·s/m, unilateral.
    fn default() -> Self {
        WallScene::default().horizontal_wall()
    }
}

impl<T: Real> HalfSpace<T> {
    /// A wall through `point_m` with outward normal `normal`.
    pub fn new(
        normal: Vector3<T>,
        point_m: Vector3<T>,
        stiffness_per_m: T,
        damping_s_per_m: T,
    ) -> Result<Self, EnvironmentError> {
        let h = Self {
            normal,
            point_m,
            stiffness_per_m,
            damping_s_per_m,
            unilateral: true,
        };
        h.validate()?;
        Ok(h)
    }

    /// Checks finite values, non-zero normal, K ≥ 0 and C ≥ 0.
    pub fn validate(&self) -> Result<(), EnvironmentError> {
        finite3(&self.normal, "normal")?;
        finite3(&self.point_m, "point_m")?;
        if !gt(self.normal.norm(), T::zero()) {
            return Err(EnvironmentError::ZeroNormal);
        }
        non_negative(self.stiffness_per_m, "stiffness_per_m")?;
        non_negative(self.damping_s_per_m, "damping_s_per_m")
    }

    /// Signed distance (x − p)·n̂ from the plane, m (negative inside the wall).
    pub fn signed_distance_m(&self, position_m: &Vector3<T>) -> T {
        let norm = self.normal.norm_squared().sqrt_rn();
        if !gt(norm, T::zero()) {
            return T::zero();
        }
        (position_m - self.point_m).dot(&self.normal) / norm
    }

    /// Contact geometry, or `None` in free space (or for a zero normal).
    pub fn contact(&self, position_m: &Vector3<T>) -> Option<Contact<T>> {
        let norm = self.normal.norm_squared().sqrt_rn();
        if !gt(norm, T::zero()) {
            return None;
        }
        let n = self.normal / norm;
        let dist = (position_m - self.point_m).dot(&n);
        if dist <= T::zero() {
            Some(Contact {
                depth_m: -dist,
                normal: n,
            })
        } else {
            None
        }
    }
}

impl<T: Real> Environment<T> for HalfSpace<T> {
    fn evaluate(&self, position_m: &Vector3<T>, velocity_m_per_s: &Vector3<T>) -> Response<T> {
        let contact = self.contact(position_m);
        let effort = contact.map_or_else(Vector3::zeros, |c| {
            contact_effort(
                &c,
                velocity_m_per_s,
                self.stiffness_per_m,
                self.damping_s_per_m,
                self.unilateral,
            )
        });
        single_response(contact, effort)
    }
}

/// Which side of a [`Sphere`] is free space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SphereSide {
    /// A solid ball: free space outside, contact when |x − c| ≤ r.
    Solid,
    /// A spherical cavity: free space inside, contact when |x − c| ≥ r (the
    /// tool confined within an eyeball).
    Cavity,
}

/// A sphere with a spring-damper surface (the eye of the prototype's scene,
/// Figure 55), same contact law as [`HalfSpace`].
///
/// Solid: depth r − |x − c|, normal (x − c)/|x − c|; at the exact centre the
/// normal is taken as +Z. Cavity: depth |x − c| − r, normal −(x − c)/|x − c|.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "T: nalgebra::Scalar + serde::Serialize",
        deserialize = "T: Real + serde::Deserialize<'de>"
    ))
)]
pub struct Sphere<T> {
    /// Centre c, m.
    pub centre_m: Vector3<T>,
    /// Radius r, m.
    pub radius_m: T,
    /// Which side is free.
    pub side: SphereSide,
    /// K: stiffness, effort unit per m.
    pub stiffness_per_m: T,
    /// C: damping, effort unit · s/m.
    pub damping_s_per_m: T,
    /// Clamp the normal effort at zero (no pulling).
    pub unilateral: bool,
}

impl<T: Real> Default for Sphere<T> {
    /// Our stand-in for the eye of Figure 55 (the dissertation gives no
    /// dimensions): a solid ball of radius 0.012 m (a human eyeball is about
    /// 24 mm across) centred at (0, 0, 0.074) m, so that its top touches the
    /// horizontal wall plane z = 0.086 m ("o plano ... praticamente no topo da
    /// figura do olho"), with the section 7.1 gains.
    fn default() -> Self {
        Self {
            centre_m: Vector3::new(T::zero(), T::zero(), real(0.074)),
            radius_m: real(0.012),
            side: SphereSide::Solid,
            stiffness_per_m: real(8.0e4),
            damping_s_per_m: real(4000.0),
            unilateral: true,
        }
    }
}

impl<T: Real> Sphere<T> {
    /// Checks finite values, r > 0, K ≥ 0 and C ≥ 0.
    pub fn validate(&self) -> Result<(), EnvironmentError> {
        finite3(&self.centre_m, "centre_m")?;
        positive(self.radius_m, "radius_m")?;
        non_negative(self.stiffness_per_m, "stiffness_per_m")?;
        non_negative(self.damping_s_per_m, "damping_s_per_m")
    }

    /// Contact geometry, or `None` in free space.
    pub fn contact(&self, position_m: &Vector3<T>) -> Option<Contact<T>> {
        let rel = position_m - self.centre_m;
        let dist = rel.norm_squared().sqrt_rn();
        let radial = if dist > T::zero() {
            rel / dist
        } else {
            Vector3::z()
        };
        match self.side {
            SphereSide::Solid if dist <= self.radius_m => Some(Contact {
                depth_m: self.radius_m - dist,
                normal: radial,
            }),
            SphereSide::Cavity if dist >= self.radius_m => Some(Contact {
                depth_m: dist - self.radius_m,
                normal: -radial,
            }),
            _ => None,
        }
    }
}

impl<T: Real> Environment<T> for Sphere<T> {
    fn evaluate(&self, position_m: &Vector3<T>, velocity_m_per_s: &Vector3<T>) -> Response<T> {
        let contact = self.contact(position_m);
        let effort = contact.map_or_else(Vector3::zeros, |c| {
            contact_effort(
                &c,
                velocity_m_per_s,
                self.stiffness_per_m,
                self.damping_s_per_m,
                self.unilateral,
            )
        });
        single_response(contact, effort)
    }
}

/// One primitive of a [`Scene`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive<T> {
    /// A wall.
    HalfSpace(HalfSpace<T>),
    /// A ball or a cavity.
    Sphere(Sphere<T>),
}

impl<T: Real> Primitive<T> {
    /// Contact geometry, or `None` in free space.
    pub fn contact(&self, position_m: &Vector3<T>) -> Option<Contact<T>> {
        match self {
            Self::HalfSpace(h) => h.contact(position_m),
            Self::Sphere(s) => s.contact(position_m),
        }
    }

    /// Checks the primitive's parameters.
    pub fn validate(&self) -> Result<(), EnvironmentError> {
        match self {
            Self::HalfSpace(h) => h.validate(),
            Self::Sphere(s) => s.validate(),
        }
    }
}

impl<T: Real> Environment<T> for Primitive<T> {
    fn evaluate(&self, position_m: &Vector3<T>, velocity_m_per_s: &Vector3<T>) -> Response<T> {
        match self {
            Self::HalfSpace(h) => h.evaluate(position_m, velocity_m_per_s),
            Self::Sphere(s) => s.evaluate(position_m, velocity_m_per_s),
        }
    }
}

impl<T> From<HalfSpace<T>> for Primitive<T> {
    fn from(h: HalfSpace<T>) -> Self {
        Self::HalfSpace(h)
    }
}

impl<T> From<Sphere<T>> for Primitive<T> {
    fn from(s: Sphere<T>) -> Self {
        Self::Sphere(s)
    }
}

/// Up to `N` primitives (N ≤ [`MAX_PRIMITIVES`], checked at compile time)
/// whose efforts add up. Stored in a fixed array: no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene<T, const N: usize> {
    slots: [Option<Primitive<T>>; N],
    len: usize,
}

impl<T: Real, const N: usize> Default for Scene<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const N: usize> Scene<T, N> {
    const CAPACITY_OK: () = assert!(N <= MAX_PRIMITIVES, "Scene capacity exceeds MAX_PRIMITIVES");

    /// An empty scene.
    pub fn new() -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::CAPACITY_OK;
        Self {
            slots: [None; N],
            len: 0,
        }
    }

    /// Adds a primitive (validated); returns its index (its bit in
    /// [`Response::contact_mask`]). Offline.
    pub fn push(&mut self, primitive: impl Into<Primitive<T>>) -> Result<usize, EnvironmentError> {
        let primitive = primitive.into();
        primitive.validate()?;
        if self.len >= N {
            return Err(EnvironmentError::SceneFull);
        }
        self.slots[self.len] = Some(primitive);
        self.len += 1;
        Ok(self.len - 1)
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the scene has no primitive.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Primitive `index`, if present.
    pub fn get(&self, index: usize) -> Option<&Primitive<T>> {
        self.slots.get(index).and_then(|s| s.as_ref())
    }

    /// Contact geometry of primitive `index` at `position_m`.
    pub fn contact(&self, index: usize, position_m: &Vector3<T>) -> Option<Contact<T>> {
        self.get(index).and_then(|p| p.contact(position_m))
    }
}

impl<T: Real, const N: usize> Environment<T> for Scene<T, N> {
    /// Sum of the primitives' efforts; mask bit i for primitive i. Control tick.
    fn evaluate(&self, position_m: &Vector3<T>, velocity_m_per_s: &Vector3<T>) -> Response<T> {
        let mut out = Response::free();
        for (i, p) in self.slots.iter().enumerate().take(self.len) {
            if let Some(p) = p {
                let r = p.evaluate(position_m, velocity_m_per_s);
                if r.any_contact() {
                    out.effort += r.effort;
                    out.contact_mask |= 1u32 << i;
                    if r.max_depth_m > out.max_depth_m {
                        out.max_depth_m = r.max_depth_m;
                    }
                }
            }
        }
        out
    }
}

/// The four contact cases of sections 7.1-7.3 (numbered 1-4 there).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WallCase {
    /// 1: Z > 0.086 and Y < 0.01, free motion.
    Free,
    /// 2: Z ≤ 0.086 and Y < 0.01, on the horizontal wall only.
    Horizontal,
    /// 3: Z > 0.086 and Y ≥ 0.01, on the vertical wall only.
    Vertical,
    /// 4: Z ≤ 0.086 and Y ≥ 0.01, in the corner, on both walls.
    Both,
}

impl WallCase {
    /// From a [`WallScene`] contact mask (bit 0 horizontal, bit 1 vertical).
    pub fn from_mask(mask: u32) -> Self {
        match (mask & 1 != 0, mask & 2 != 0) {
            (false, false) => Self::Free,
            (true, false) => Self::Horizontal,
            (false, true) => Self::Vertical,
            (true, true) => Self::Both,
        }
    }

    /// The dissertation's case number, 1..=4.
    pub fn number(self) -> u8 {
        match self {
            Self::Free => 1,
            Self::Horizontal => 2,
            Self::Vertical => 3,
            Self::Both => 4,
        }
    }

    /// Whether the horizontal wall (z) is in contact.
    pub fn horizontal(self) -> bool {
        matches!(self, Self::Horizontal | Self::Both)
    }

    /// Whether the vertical wall (y) is in contact.
    pub fn vertical(self) -> bool {
        matches!(self, Self::Vertical | Self::Both)
    }
}

/// The two walls of Figure 40 as an impedance environment (section 7.1):
/// horizontal wall z = `horizontal_wall_z_m` (solid below, normal +Z) and
/// vertical wall y = `vertical_wall_y_m` (solid for larger y, normal −Y).
///
/// In contact the effort is E = −(K_p x̃ + K_D ẋ) of (7.1.1)-(7.1.3) with the
/// diagonal gains of the case table ([`WallScene::diagonal_gains`]); X never
/// gets a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct WallScene<T> {
    /// Height of the horizontal wall, m (0.086; printed "0.86" in the case
    /// conditions).
    pub horizontal_wall_z_m: T,
    /// Position of the vertical wall, m (0.01).
    pub vertical_wall_y_m: T,
    /// K_parede: stiffness, effort unit per m (8·10⁴ V/m in 7.1).
    pub stiffness_per_m: T,
    /// C_parede: damping, effort unit · s/m (4000 V·s/m in 7.1).
    pub damping_s_per_m: T,
    /// Clamp each wall's normal effort at zero (see [`HalfSpace`]); `false`
    /// reproduces the linear law (7.1.1) exactly.
    pub unilateral: bool,
}

impl<T: Real> Default for WallScene<T> {
    /// Section 7.1: walls at z = 0.086 m and y = 0.01 m, K = 8·10⁴ V/m,
    /// C = 4000 V·s/m; unilateral (a wall that cannot pull).
    fn default() -> Self {
        Self {
            horizontal_wall_z_m: real(0.086),
            vertical_wall_y_m: real(0.01),
            stiffness_per_m: real(8.0e4),
            damping_s_per_m: real(4000.0),
            unilateral: true,
        }
    }
}

impl<T: Real> WallScene<T> {
    /// The section 7.1 scene (same as `Default`).
    pub fn dissertation() -> Self {
        Self::default()
    }

    /// Checks finite positions and K, C ≥ 0.
    pub fn validate(&self) -> Result<(), EnvironmentError> {
        for (name, v) in [
            ("horizontal_wall_z_m", self.horizontal_wall_z_m),
            ("vertical_wall_y_m", self.vertical_wall_y_m),
        ] {
            validate::finite(name, v).map_err(EnvironmentError::Invalid)?;
        }
        non_negative(self.stiffness_per_m, "stiffness_per_m")?;
        non_negative(self.damping_s_per_m, "damping_s_per_m")
    }

    /// The horizontal wall as a [`HalfSpace`] (normal +Z).
    pub fn horizontal_wall(&self) -> HalfSpace<T> {
        HalfSpace {
            normal: Vector3::z(),
            point_m: Vector3::new(T::zero(), T::zero(), self.horizontal_wall_z_m),
            stiffness_per_m: self.stiffness_per_m,
            damping_s_per_m: self.damping_s_per_m,
            unilateral: self.unilateral,
        }
    }

    /// The vertical wall as a [`HalfSpace`] (normal −Y).
    pub fn vertical_wall(&self) -> HalfSpace<T> {
        HalfSpace {
            normal: -Vector3::y(),
            point_m: Vector3::new(T::zero(), self.vertical_wall_y_m, T::zero()),
            stiffness_per_m: self.stiffness_per_m,
            damping_s_per_m: self.damping_s_per_m,
            unilateral: self.unilateral,
        }
    }

    /// The two walls as a general [`Scene`] (index 0 horizontal, 1 vertical).
    pub fn to_scene(&self) -> Result<Scene<T, 2>, EnvironmentError> {
        self.validate()?;
        let mut s = Scene::new();
        s.push(self.horizontal_wall())?;
        s.push(self.vertical_wall())?;
        Ok(s)
    }

    /// The contact case at `position_m`: Z ≤ z_wall is on the horizontal wall,
    /// Y ≥ y_wall on the vertical wall.
    pub fn case(&self, position_m: &Vector3<T>) -> WallCase {
        let h = position_m.z <= self.horizontal_wall_z_m;
        let v = position_m.y >= self.vertical_wall_y_m;
        WallCase::from_mask(u32::from(h) | (u32::from(v) << 1))
    }

    /// Diagonals of K_p and K_D of the 7.1 case table for `case`: K and C on
    /// the Y entry when on the vertical wall, on the Z entry when on the
    /// horizontal wall, zero elsewhere.
    pub fn diagonal_gains(&self, case: WallCase) -> (Vector3<T>, Vector3<T>) {
        let (k, c) = (self.stiffness_per_m, self.damping_s_per_m);
        let mut kp = Vector3::zeros();
        let mut kd = Vector3::zeros();
        if case.vertical() {
            kp.y = k;
            kd.y = c;
        }
        if case.horizontal() {
            kp.z = k;
            kd.z = c;
        }
        (kp, kd)
    }
}

impl<T: Real> Environment<T> for WallScene<T> {
    /// Sum of the two walls: bit 0 horizontal, bit 1 vertical. Control tick.
    fn evaluate(&self, position_m: &Vector3<T>, velocity_m_per_s: &Vector3<T>) -> Response<T> {
        let mut out = Response::free();
        for (bit, wall) in [self.horizontal_wall(), self.vertical_wall()].iter().enumerate() {
            let r = wall.evaluate(position_m, velocity_m_per_s);
            if r.any_contact() {
                out.effort += r.effort;
                out.contact_mask |= 1 << bit;
                if r.max_depth_m > out.max_depth_m {
                    out.max_depth_m = r.max_depth_m;
                }
            }
        }
        out
    }
}

/// Walls bounding one axis of a [`VirtualMass`]: free space is
/// `lower_m < x < upper_m`; contact when x ≤ lower_m or x ≥ upper_m.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AxisWalls<T> {
    /// Wall below the free space along this axis, m (`None`: no wall).
    pub lower_m: Option<T>,
    /// Wall above the free space along this axis, m (`None`: no wall).
    pub upper_m: Option<T>,
}

impl<T> Default for AxisWalls<T> {
    /// No wall on either side.
    fn default() -> Self {
        Self {
            lower_m: None,
            upper_m: None,
        }
    }
}

impl<T: Real> AxisWalls<T> {
    /// The wall position if coordinate `x_m` is in contact.
    pub fn wall_in_contact(&self, x_m: T) -> Option<T> {
        match (self.lower_m, self.upper_m) {
            (Some(lo), _) if x_m <= lo => Some(lo),
            (_, Some(hi)) if x_m >= hi => Some(hi),
            _ => None,
        }
    }
}

/// Parameters of the admittance virtual environment of section 7.2 and the
/// force-reference environment of section 7.3: a mass m_v that, against an
/// axis wall, also feels a spring K_v and a damper b_v.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct VirtualMassParams<T> {
    /// m_v: virtual mass, kg (0.050).
    pub mass_kg: T,
    /// K_v: wall stiffness, N/m (80000).
    pub stiffness_n_per_m: T,
    /// b_v: wall damping, N·s/m (100).
    pub damping_n_s_per_m: T,
    /// Walls of the X, Y and Z axes (base frame).
    pub walls: [AxisWalls<T>; 3],
    /// b_f: damping of the virtual mass in free motion, N·s/m (4; not in
    /// the dissertation, whose free mass has none): an unopposed force F
    /// gives the bounded drift velocity F/b_f (0.3 N → 75 mm/s) instead of
    /// a reference that accelerates without limit.
    pub free_damping_n_s_per_m: T,
    /// The workspace box of the reference, per axis (base frame), rendered
    /// as walls with K_v and b_v on the virtual mass's own position, so the
    /// reference never leaves the box (not in the dissertation). Default
    /// x, y ∈ [−0.02, 0.02] m, z ∈ [0.082, 0.12] m: every point of it, and 1 mm beyond, is
    /// reachable with the joints inside the mechanical stops [0, 1.45] rad
    /// of the default device (checked by a test in host-sim).
    pub workspace: [AxisWalls<T>; 3],
}

impl<T: Real> Default for VirtualMassParams<T> {
    /// [`VirtualMassParams::dissertation`] with this crate's additions:
    /// b_f = 4 N·s/m of free-motion damping and the workspace box
    /// ([`VirtualMassParams::default_workspace`]).
    fn default() -> Self {
        Self {
            free_damping_n_s_per_m: real(4.0),
            workspace: Self::default_workspace(),
            ..Self::dissertation()
        }
    }
}

impl<T: Real> VirtualMassParams<T> {
    /// Section 7.2 exactly: m_v = 0.050 kg, K_v = 80000 N/m, b_v = 100
    /// N·s/m; no wall along X, the vertical wall above the free space along
    /// Y at 0.01 m, the horizontal wall below it along Z at 0.086 m; no
    /// free-motion damping, no workspace box.
    pub fn dissertation() -> Self {
        Self {
            mass_kg: real(0.05),
            stiffness_n_per_m: real(80000.0),
            damping_n_s_per_m: real(100.0),
            walls: [
                AxisWalls::default(),
                AxisWalls {
                    lower_m: None,
                    upper_m: Some(real(0.01)),
                },
                AxisWalls {
                    lower_m: Some(real(0.086)),
                    upper_m: None,
                },
            ],
            free_damping_n_s_per_m: T::zero(),
            workspace: [AxisWalls::default(); 3],
        }
    }

    /// The default [`VirtualMassParams::workspace`] box.
    pub fn default_workspace() -> [AxisWalls<T>; 3] {
        let side = |lo: f64, hi: f64| AxisWalls {
            lower_m: Some(real(lo)),
            upper_m: Some(real(hi)),
        };
        [side(-0.02, 0.02), side(-0.02, 0.02), side(0.082, 0.12)]
    }

    /// Checks m_v > 0, K_v > 0, b_v ≥ 0, b_f ≥ 0, finite walls with
    /// lower < upper.
    pub fn validate(&self) -> Result<(), EnvironmentError> {
        positive(self.mass_kg, "mass_kg")?;
        positive(self.stiffness_n_per_m, "stiffness_n_per_m")?;
        non_negative(self.damping_n_s_per_m, "damping_n_s_per_m")?;
        non_negative(self.free_damping_n_s_per_m, "free_damping_n_s_per_m")?;
        for w in self.walls.iter().chain(self.workspace.iter()) {
            for v in [w.lower_m, w.upper_m].into_iter().flatten() {
                validate::finite("walls", v).map_err(EnvironmentError::Invalid)?;
            }
            if let (Some(lo), Some(hi)) = (w.lower_m, w.upper_m) {
                if !gt(hi, lo) {
                    return Err(EnvironmentError::WallsCrossed);
                }
            }
        }
        Ok(())
    }

    /// Which axes are in contact at `position_m`: the wall position per axis.
    pub fn contacts(&self, position_m: &Vector3<T>) -> [Option<T>; 3] {
        [
            self.walls[0].wall_in_contact(position_m.x),
            self.walls[1].wall_in_contact(position_m.y),
            self.walls[2].wall_in_contact(position_m.z),
        ]
    }

    /// True when `position_m` lies inside the [`Self::workspace`] box (its
    /// walls included; an axis without a wall is unbounded). A reference
    /// starting outside would be thrown at the box by its stiff walls.
    ///
    /// ```
    /// use delta_core::environment::VirtualMassParams;
    /// use delta_core::nalgebra::Vector3;
    /// let p = VirtualMassParams::<f32>::default(); // z ∈ [0.082, 0.12] m
    /// assert!(p.workspace_contains(&Vector3::new(0.0, 0.0, 0.091)));
    /// assert!(!p.workspace_contains(&Vector3::new(0.0, 0.0, 0.05)));
    /// ```
    pub fn workspace_contains(&self, position_m: &Vector3<T>) -> bool {
        self.workspace
            .iter()
            .zip(position_m.iter())
            .all(|(w, &x)| w.lower_m.map_or(true, |lo| x >= lo) && w.upper_m.map_or(true, |hi| x <= hi))
    }

    /// Which axes of a reference at `position_m` are on the workspace box:
    /// the box wall per axis.
    pub fn workspace_contacts(&self, position_m: &Vector3<T>) -> [Option<T>; 3] {
        [
            self.workspace[0].wall_in_contact(position_m.x),
            self.workspace[1].wall_in_contact(position_m.y),
            self.workspace[2].wall_in_contact(position_m.z),
        ]
    }

    /// Reference force of the force-control strategy (section 7.3), N: the
    /// force a user must apply for the virtual system to be in the measured
    /// state, per axis F_ref = m_v ẍ, plus b_v ẋ + K_v (x − x_wall) on an axis
    /// in contact (e.g. F_z,ref = m_v Z̈ + b_v Ż + K_v (Z − 0.086), with 0.86
    /// misprinted for 0.086); on a free axis b_f ẋ
    /// ([`Self::free_damping_n_s_per_m`]), and the [`Self::workspace`] box
    /// walls count as walls. Note the sign: this is the force on the virtual
    /// system, opposite to the reaction E an impedance wall exerts. Inputs in
    /// m, m/s, m/s² (velocity and acceleration from the 200 rad/s filtered
    /// differentiators of 7.3). Control tick.
    pub fn reference_force(
        &self,
        position_m: &Vector3<T>,
        velocity_m_per_s: &Vector3<T>,
        acceleration_m_per_s2: &Vector3<T>,
    ) -> Vector3<T> {
        let contacts = self.contacts(position_m);
        let boxed = self.workspace_contacts(position_m);
        let mut f = acceleration_m_per_s2 * self.mass_kg;
        for (i, (wall, box_wall)) in contacts.iter().zip(boxed.iter()).enumerate() {
            match wall.or(*box_wall) {
                Some(w) => {
                    f[i] += self.damping_n_s_per_m * velocity_m_per_s[i]
                        + self.stiffness_n_per_m * (position_m[i] - w);
                }
                None => f[i] += self.free_damping_n_s_per_m * velocity_m_per_s[i],
            }
        }
        f
    }
}

/// The admittance virtual environment of section 7.2 ("bloco 5" of
/// Figure 37): per axis m_v ẍ_v = F_measured − [b_v ẋ_v + K_v (x_v − x_wall)]
/// (the bracket only in contact), integrated every tick to give the position
/// reference (x_ref, ẋ_ref) of the position loop.
///
/// These are the state-space systems printed per contact case: v̇ = A v + B u
/// (+ E in contact) with v = (x_ref, ẋ_ref), u = F^ext_m,
/// A = [[0, 1], [0, 0]] free and [[0, 1], [−K_v/m_v, −b_v/m_v]] in contact,
/// B = (0, 1/m_v), E = (0, x_wall K_v/m_v). The text adds E to the output
/// equation y = C v + D u + E; it belongs to the state equation (it is what
/// makes x_wall the spring's rest position), and that is how it is used here.
///
/// # Discretisation
///
/// Exact zero-order-hold solution of the case's linear system over the tick
/// (the force is held constant; the contact case is chosen at the start of
/// the tick). Free: x ← x + v h + F h²/(2m), v ← v + F h/m. In contact, about
/// the equilibrium x_eq = x_wall + F/K_v, with α = b_v/(2m_v), ω² = K_v/m_v:
/// e(h) = e^{−αh}[e₀ c(h) + (ė₀ + α e₀) s(h)],
/// ė(h) = e^{−αh}[ė₀ c(h) − (α ė₀ + ω² e₀) s(h)], with c = cos βh,
/// s = sin(βh)/β, β² = ω² − α² (cosh/sinh when over-damped). This is exact
/// for any step, so it is stable and has the right damping at 1 kHz, where
/// ω = 1265 rad/s (ωh = 1.26): explicit Euler of the same system is stable
/// only while h < b_v/K_v (= 1.25 ms here; never without damping) and even
/// then decays by 0.775 per tick instead of the true e^{−αh} = 0.368.
/// Control tick (a few transcendental calls per axis in contact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirtualMass<T> {
    params: VirtualMassParams<T>,
    position_m: Vector3<T>,
    velocity_m_per_s: Vector3<T>,
}

impl<T: Real> VirtualMass<T> {
    /// A virtual mass at rest at `position_m` (e.g. the platform's initial
    /// position (0, 0, 0.091) m). Offline.
    pub fn new(params: VirtualMassParams<T>, position_m: Vector3<T>) -> Result<Self, EnvironmentError> {
        params.validate()?;
        finite3(&position_m, "position_m")?;
        Ok(Self {
            params,
            position_m,
            velocity_m_per_s: Vector3::zeros(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &VirtualMassParams<T> {
        &self.params
    }

    /// Reference position x_ref, m.
    pub fn position_m(&self) -> Vector3<T> {
        self.position_m
    }

    /// Reference velocity ẋ_ref, m/s.
    pub fn velocity_m_per_s(&self) -> Vector3<T> {
        self.velocity_m_per_s
    }

    /// Overwrites the state (e.g. re-synchronise with the platform). Non-finite
    /// values are ignored.
    pub fn set_state(&mut self, position_m: Vector3<T>, velocity_m_per_s: Vector3<T>) {
        if validate::all_finite(&position_m) && validate::all_finite(&velocity_m_per_s) {
            self.position_m = position_m;
            self.velocity_m_per_s = velocity_m_per_s;
        }
    }

    /// Advances by `dt_s` (s) under the measured force `force_n` (N, base
    /// frame), with the contact case of each axis chosen from the virtual
    /// mass's own position. Returns the new (x_ref m, ẋ_ref m/s). A
    /// non-positive or non-finite `dt_s` or a non-finite force leaves the
    /// state unchanged. Control tick.
    pub fn step(&mut self, force_n: &Vector3<T>, dt_s: T) -> (Vector3<T>, Vector3<T>) {
        let contacts = self.params.contacts(&self.position_m);
        self.step_with_contacts(force_n, &contacts, dt_s)
    }

    /// As [`step`](Self::step), but with the contact case chosen from the
    /// measured platform position `platform_position_m` (m), as the case
    /// conditions of 7.2 are written in terms of the platform's Y and Z.
    /// Control tick.
    pub fn step_at(
        &mut self,
        force_n: &Vector3<T>,
        platform_position_m: &Vector3<T>,
        dt_s: T,
    ) -> (Vector3<T>, Vector3<T>) {
        let contacts = self.params.contacts(platform_position_m);
        self.step_with_contacts(force_n, &contacts, dt_s)
    }

    fn step_with_contacts(
        &mut self,
        force_n: &Vector3<T>,
        contacts: &[Option<T>; 3],
        dt_s: T,
    ) -> (Vector3<T>, Vector3<T>) {
        if !(dt_s > T::zero() && dt_s.is_finite() && validate::all_finite(force_n)) {
            return (self.position_m, self.velocity_m_per_s);
        }
        // A scenario wall first; else the workspace box, on the mass's own
        // position.
        let boxed = self.params.workspace_contacts(&self.position_m);
        let contacts = [
            contacts[0].or(boxed[0]),
            contacts[1].or(boxed[1]),
            contacts[2].or(boxed[2]),
        ];
        for (i, wall) in contacts.iter().enumerate() {
            let (x, v) = match wall {
                None => self.free_axis(self.position_m[i], self.velocity_m_per_s[i], force_n[i], dt_s),
                Some(w) => {
                    self.contact_axis(self.position_m[i], self.velocity_m_per_s[i], force_n[i], *w, dt_s)
                }
            };
            self.position_m[i] = x;
            self.velocity_m_per_s[i] = v;
        }
        (self.position_m, self.velocity_m_per_s)
    }

    /// Free motion over h under F held, m v̇ = F − b_f v, exactly: with
    /// τ = m/b_f and v∞ = F/b_f, v(h) = v∞ + (v − v∞) e^{−h/τ},
    /// x(h) = x + v∞ h + (v − v∞) τ (1 − e^{−h/τ}); b_f = 0: constant
    /// acceleration F/m.
    fn free_axis(&self, x: T, v: T, f: T, h: T) -> (T, T) {
        let m = self.params.mass_kg;
        let b = self.params.free_damping_n_s_per_m;
        if b > T::zero() {
            let tau = m / b;
            let v_inf = f / b;
            let decay = (-h / tau).exp();
            (
                x + v_inf * h + (v - v_inf) * tau * (T::one() - decay),
                v_inf + (v - v_inf) * decay,
            )
        } else {
            let a = f / m;
            (x + v * h + a * h * h / real(2.0), v + a * h)
        }
    }

    fn contact_axis(&self, x: T, v: T, f: T, wall: T, h: T) -> (T, T) {
        let p = &self.params;
        let alpha = p.damping_n_s_per_m / (real::<T>(2.0) * p.mass_kg);
        let w2 = p.stiffness_n_per_m / p.mass_kg;
        let x_eq = wall + f / p.stiffness_n_per_m;
        let e0 = x - x_eq;
        let d = w2 - alpha * alpha;
        // (e^{−αh} c(h), e^{−αh} s(h))
        let (ec, es) = if d > T::zero() {
            let beta = d.sqrt();
            let decay = (-alpha * h).exp();
            let (sn, cs) = crate::trig::sin_cos(beta * h);
            (decay * cs, decay * sn / beta)
        } else if d < T::zero() {
            let gamma = (-d).sqrt();
            if gamma * h < T::one() {
                let decay = (-alpha * h).exp();
                (decay * (gamma * h).cosh(), decay * (gamma * h).sinh() / gamma)
            } else {
                let slow = ((gamma - alpha) * h).exp();
                let fast = (-(gamma + alpha) * h).exp();
                (
                    (slow + fast) / real(2.0),
                    (slow - fast) / (real::<T>(2.0) * gamma),
                )
            }
        } else {
            let decay = (-alpha * h).exp();
            (decay, h * decay)
        };
        let e = e0 * ec + (v + alpha * e0) * es;
        let de = v * ec - (alpha * v + w2 * e0) * es;
        (x_eq + e, de)
    }
}

crate::impl_cast!(WallScene {
    horizontal_wall_z_m,
    vertical_wall_y_m,
    stiffness_per_m,
    damping_s_per_m,
    unilateral
});
crate::impl_cast!(AxisWalls { lower_m, upper_m });
crate::impl_cast!(VirtualMassParams {
    mass_kg,
    stiffness_n_per_m,
    damping_n_s_per_m,
    walls,
    free_damping_n_s_per_m,
    workspace
});
