#![doc = include_str!("../README.md")]
//!
//! Offline research and design tools of delta-haptics (`std`), outside the
//! device crates' tick path:
//!
//! * [`workspace`]: workspace volume and isotropy sweeps by the grid method
//!   of sections 3.8-3.9 (the correct all-legs estimator and a faithful port
//!   of the dissertation's MATLAB routines, leg-1 bug included);
//! * the dimensional synthesis of section 3.9, reproduced and extended into
//!   a design tool: a [`design::Design`] (a_1, a_2, L_P, L_B) →
//!   [`evaluate::Evaluator`] (grid integrals W (3.8.1) and η (3.9.2) by
//!   [`grid`] or by the MATLAB port of [`workspace`], haptic metrics over a
//!   required sphere by [`haptic`], constraint check) →
//!   [`synthesis::synthesise`] (the optimisation, by [`optimise`]) or
//!   [`pareto::pareto_sweep`] (the trade-off front); [`noise`] measures the
//!   grid noise of the estimates;
//! * [`identification`]: base-parameter identification of the Delta from
//!   an excitation run (regressor, least squares, standard deviations,
//!   excitation ranking by condition number);
//! * [`serial_chain`]: serial-chain kinematics and dynamics (the course
//!   notes' Newton-Euler, the BRAHMA thumb) used to cross-check the Delta
//!   model;
//! * the analyses of the closed loop: [`poles`] (closed-loop poles of the
//!   position and force loops, section 7.2-7.3), [`stability`] (the
//!   largest stable wall stiffness against the loop rate, with the
//!   passivity bounds), [`wall_study`] (a wall rendered on the device, as a
//!   local model and host-side over a link), [`signal`] (the ripple
//!   metric's high-pass filter); [`closed_loop`] holds what the two
//!   closed-loop studies share.
//!
//! Everything runs in parallel with rayon and allocates freely: none of it
//! belongs in the control tick.
#![warn(missing_docs)]

pub mod closed_loop;
pub mod design;
pub mod evaluate;
pub mod grid;
pub mod haptic;
pub mod identification;
pub mod linalg;
pub mod noise;
pub mod optimise;
pub mod pareto;
pub mod poles;
pub mod serial_chain;
pub mod signal;
pub mod stability;
pub mod synthesis;
pub mod wall_study;
pub mod workspace;
