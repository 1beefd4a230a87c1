//! delta-api's integration tests, one binary (one link): the API against
//! the real-time simulator (`sim`), against the firmware in QEMU and the
//! emulated board (`devices`), the simulated device with an as-built
//! plant (`DELTA_HAPTICS_PLANT`, in `sim`) and the I/O thread's priority
//! request (`priority`); `common` holds their helpers.

mod common;
mod devices;
mod priority;
mod sim;
