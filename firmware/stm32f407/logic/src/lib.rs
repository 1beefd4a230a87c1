//! The logic of the STM32F407 board firmware that can be written without
//! registers, so that it is unit-tested on the host: the firmware
//! (`../src`) only moves values between these functions and the
//! peripherals.
//!
//! * [`dma`]: DMA buffers shared with a stream, the stream flag layout.
//! * [`rx_ring`]: reading a circular receive DMA stream (USART RX).
//! * [`tx_queue`]: the transmit queue sent by DMA in contiguous chunks.
//! * [`usb_tx`]: the USB transmit queue cut into 64-byte bulk packets.
//! * [`interface`]: the host interface (UART or USB) and the telemetry
//!   decimation per interface.
//! * [`frame`]: what the receive interrupts do with a decoded frame
//!   (link alive, host interface, emergency stop, queue for the dispatch).
//! * [`gate`]: the output gate (Fault: PWM low, drivers braked).
//! * [`direction`]: glitch-free direction changes of a sign/magnitude
//!   H-bridge behind preloaded compare registers.
//! * [`encoder`]: 16/32-bit counter extension, timer input-filter times.
//! * [`force`]: oversampled force ADC: means, tare, VDDA.
//! * [`iwdg`]: independent watchdog prescaler/reload for a timeout.
//! * [`timing`]: timer periods (centre-aligned PWM, tick), USART baud divider.
//! * [`monitor`]: data staleness, button debouncing, the board's own fault
//!   conditions and the controller's fault kind of each.
//! * [`crash`]: the record a fault handler leaves for the next boot.
//! * [`stall`]: the tick's stall monitor (outputs off when no tick completes).
//! * [`bounded_wait`]: every wait for hardware has a bound.
//!
//! Register-level facts are cited from the STM32F405/407 reference manual
//! RM0090 (Rev 19) and the STM32F407 datasheet DS8626.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(test)]
extern crate std;

pub mod crash;
pub mod direction;
pub mod dma;
pub mod encoder;
pub mod force;
pub mod frame;
pub mod gate;
pub mod interface;
pub mod iwdg;
pub mod monitor;
pub mod rx_ring;
pub mod stall;
pub mod timing;
pub mod tx_queue;
pub mod usb_tx;

/// Polls `ready` at most `max_polls` times; true as soon as it holds. The
/// board's only way of waiting for hardware: every wait has a bound, and
/// the caller decides what a timeout means.
pub fn bounded_wait(max_polls: u32, mut ready: impl FnMut() -> bool) -> bool {
    (0..max_polls).any(|_| ready())
}

#[cfg(test)]
mod tests {
    use super::bounded_wait;

    #[test]
    fn bounded_wait_stops_at_the_first_success_or_the_bound() {
        let mut polls = 0;
        assert!(bounded_wait(10, || {
            polls += 1;
            polls == 3
        }));
        assert_eq!(polls, 3);
        polls = 0;
        assert!(!bounded_wait(10, || {
            polls += 1;
            false
        }));
        assert_eq!(polls, 10);
        assert!(!bounded_wait(0, || true));
    }
}
