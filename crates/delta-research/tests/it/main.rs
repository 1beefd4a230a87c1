//! delta-research's integration tests, one binary (one link): the
//! dimensional synthesis end to end (`design`) and the serial chains
//! against closed forms (`serial_chain`), the wall rendered on the device,
//! as a local model and host-side (`wall_study`).

mod design;
mod serial_chain;
mod wall_study;
