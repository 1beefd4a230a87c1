//! delta-api's integration tests, one binary (one link): the API against
//! the real-time simulator (`sim`), against the firmware in QEMU and the
//! emulated board (`devices`), and the simulated device with an as-built
//! plant (`DELTA_HAPTICS_PLANT`, in `sim`); `common` holds their helpers.

mod common;
mod devices;
mod sim;
