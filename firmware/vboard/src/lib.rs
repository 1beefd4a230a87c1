//! The virtual STM32F407 board (see README.md and `docs/virtual-board.md`):
//! the unmodified release ELF of `firmware/stm32f407` on unicorn's
//! Cortex-M4F core, with register models of what the firmware touches.
//!
//! **Time.** One executed instruction is one cycle of the 168 MHz core
//! clock (no pipeline or wait-state model); `WFI` sleeps until the next
//! event (a timer update, a DMA transfer, a UART byte). Every timer,
//! DMA and UART event is computed from that cycle count, so a run is a
//! pure function of the image and its inputs: deterministic and
//! independent of the host's speed.

pub mod lockstep;
pub mod machine;
pub mod periph;
pub mod plant;
pub mod regs;
pub mod serve;

pub use machine::{Board, BoardError, Injection, Stop};
pub use plant::{PlantLoop, PlantLoopError};

/// Where `cargo build --release` in `firmware/stm32f407` leaves the board's
/// image (relative to this crate), or why it is not there.
pub fn release_image() -> Result<std::path::PathBuf, BoardError> {
    let elf = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../stm32f407/target/thumbv7em-none-eabihf/release/delta-firmware-stm32f407");
    if elf.exists() {
        Ok(elf)
    } else {
        Err(BoardError::Elf(format!(
            "{} is missing: build it with `cargo build --release` in firmware/stm32f407",
            elf.display()
        )))
    }
}
