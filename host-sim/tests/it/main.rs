//! host-sim's integration tests, one test binary (one link) with a module
//! per subject: the commands through the binary (`cli`, `run`, `analyze`,
//! `design`, `stability`, `faults`, `device`, `view` with its headless
//! browser), the control rates (`rates`), the plant's integration step (`integrator`), the runs
//! through QEMU against in-process (`pil`), as-built plants and `robustness` (`as_built`) and
//! identification (`identify`).

mod analyze;
mod as_built;
mod browser;
mod cli;
mod design;
mod device;
mod faults;
mod identify;
mod integrator;
mod pil;
mod rates;
mod run;
mod stability;
mod vboard;
mod view;
