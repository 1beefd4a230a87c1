//! `libdrd.so`: the same library as `libdhd.so` (crate `delta-dhd`) under
//! the name of the Force Dimension SDK's robotic library, which exports the
//! haptic (`dhd*`) functions too; the SDK's Python bindings
//! (`forcedimension_core`) load it from
//! `$FDSDK/lib/release/lin-x86_64-gcc/libdrd.so.*`. Every `#[no_mangle]`
//! function of `delta-dhd` is exported from here as well.

pub use dhd::*;
