//! delta-api's integration tests, one binary (one link): the API against
//! the real-time simulator (`sim`), against the firmware in QEMU and the
//! emulated board (`devices`), and the wall rendered on the device, as a
//! local model and host-side (`wall`), the I/O thread's priority request
//! (`priority`); `common` holds their helpers.

mod common;
mod devices;
mod priority;
mod sim;
mod wall;
