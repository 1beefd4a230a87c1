//! Local model mode (device-rendered haptics, [`Strategy::LocalModel`]):
//! the host uploads a small [`Scene`] (planes, spheres, boxes with
//! stiffness, damping and friction) that the device renders every tick,
//! however slowly the host updates it (30 Hz to 1 kHz).
//!
//! Updates are atomic and double-buffered: objects are written into back
//! slots tagged with their generation ([`LocalModel::write`]); a commit
//! ([`LocalModel::commit`]) checks that slots `0..count` all hold that
//! generation, validates them and stages the new scene, which
//! [`LocalModel::switch`] makes the rendered one at the start of the next
//! tick. A tick therefore always renders one whole scene, never a mix.
//!
//! [`Strategy::LocalModel`]: delta_core::control::Strategy::LocalModel

use delta_core::nalgebra::Vector3;
use delta_core::scene::{Object, Scene, MAX_OBJECTS};
use delta_proto::SceneRefusal;

/// The two buffers of the local model (fixed size, no allocation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LocalModel {
    slots: [Option<(u32, Object<f32>)>; MAX_OBJECTS],
    front: Scene<f32>,
    front_generation: u32,
    staged: Option<(u32, Scene<f32>)>,
}

impl LocalModel {
    /// Writes `object` of `generation` into back slot `slot`; false (and
    /// nothing written) when the slot does not exist. Cheap; between ticks.
    pub fn write(&mut self, generation: u32, slot: u8, object: Object<f32>) -> bool {
        match self.slots.get_mut(usize::from(slot)) {
            Some(s) => {
                *s = Some((generation, object));
                true
            }
            None => false,
        }
    }

    /// Stages slots `0..count` of `generation` as the next scene (rendered
    /// from the next tick on). A repeat of the staged or rendered
    /// generation is accepted again without effect (so the host may
    /// retransmit the commit). Offline-cheap: validates ≤ 8 objects.
    pub fn commit(&mut self, generation: u32, count: u8) -> Result<(), SceneRefusal> {
        let newest = self.staged.map_or(self.front_generation, |(g, _)| g);
        if generation == newest || generation == self.front_generation {
            return Ok(());
        }
        let ahead = generation.wrapping_sub(newest);
        if ahead >= 1 << 31 {
            return Err(SceneRefusal::Outdated { current: newest });
        }
        let max = MAX_OBJECTS as u8;
        if count > max {
            return Err(SceneRefusal::TooMany { max });
        }
        let mut scene = Scene::empty();
        for (slot, entry) in (0u8..).zip(self.slots.iter().take(usize::from(count))) {
            match entry {
                Some((g, object)) if *g == generation => {
                    scene.push(*object).map_err(|_| SceneRefusal::Invalid { slot })?;
                }
                _ => return Err(SceneRefusal::Missing { slot }),
            }
        }
        self.staged = Some((generation, scene));
        Ok(())
    }

    /// Makes the staged scene the rendered one. Call at the start of a
    /// tick. Control tick.
    pub fn switch(&mut self) {
        if let Some((g, scene)) = self.staged.take() {
            self.front = scene;
            self.front_generation = g;
        }
    }

    /// The scene rendered.
    pub fn scene(&self) -> &Scene<f32> {
        &self.front
    }

    /// Its generation (0: the empty scene of power-up).
    pub fn generation(&self) -> u32 {
        self.front_generation
    }

    /// The rendered scene's force at (x, ẋ), N. Control tick.
    pub fn force_n(&self, x_m: &Vector3<f32>, x_dot_m_per_s: &Vector3<f32>) -> Vector3<f32> {
        self.front.force_n(x_m, x_dot_m_per_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use delta_core::scene::{Material, Shape};

    fn sphere(r: f32) -> Object<f32> {
        Object {
            shape: Shape::Sphere {
                centre_m: [0.0; 3],
                radius_m: r,
            },
            material: Material {
                stiffness_n_per_m: 100.0,
                damping_n_s_per_m: 0.0,
                friction: 0.0,
            },
        }
    }

    #[test]
    fn commits_are_whole_and_switch_between_ticks() {
        let mut lm = LocalModel::default();
        assert!(lm.write(1, 0, sphere(0.01)));
        assert!(lm.write(1, 1, sphere(0.02)));
        assert!(!lm.write(1, MAX_OBJECTS as u8, sphere(0.01)));
        // Slot 2 of generation 1 was never written.
        assert_eq!(lm.commit(1, 3), Err(SceneRefusal::Missing { slot: 2 }));
        assert_eq!(lm.commit(1, 9), Err(SceneRefusal::TooMany { max: 8 }));
        assert_eq!(lm.commit(1, 2), Ok(()));
        // Not rendered before the next tick.
        assert_eq!((lm.generation(), lm.scene().len()), (0, 0));
        lm.switch();
        assert_eq!((lm.generation(), lm.scene().len()), (1, 2));
        // A repeated commit is acknowledged again, an older one refused.
        assert_eq!(lm.commit(1, 2), Ok(()));
        assert!(lm.write(3, 0, sphere(-1.0)));
        assert_eq!(lm.commit(3, 1), Err(SceneRefusal::Invalid { slot: 0 }));
        assert!(lm.write(3, 0, sphere(0.03)));
        assert_eq!(lm.commit(3, 1), Ok(()));
        assert_eq!(lm.commit(2, 1), Err(SceneRefusal::Outdated { current: 3 }));
        lm.switch();
        assert_eq!((lm.generation(), lm.scene().len()), (3, 1));
        let f = lm.force_n(&Vector3::new(0.02, 0.0, 0.0), &Vector3::zeros());
        assert!((f.x - 1.0).abs() < 1e-5, "{f}");
    }
}
