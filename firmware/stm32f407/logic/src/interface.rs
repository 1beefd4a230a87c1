//! The host interface (the "host port"): which of the board's two links (USART2, USB CDC-ACM)
//! carries the session, and how often the tick hands telemetry to it.
//!
//! **Rule.** The port a `Hello` arrived on last is the host port: replies,
//! telemetry and `State` go there and nowhere else. Before any `Hello` it
//! is the UART. Both ports keep decoding what they receive (one frame
//! decoder each), so commands are taken from either; only the outgoing
//! side follows the host port. A USB unplug does not move the port back:
//! it is link silence like a pulled UART cable, and the controller's link
//! watchdog handles it. A host on the other port takes over by sending
//! `Hello`.
//!
//! **Decimation per port.** The UART sends one telemetry (and `State`)
//! record at [`UART_TELEMETRY_HZ`] (every 20th tick at 1 kHz, every 160th
//! at 8 kHz: a record is ≈ 110 bytes, 10 ms at 115 200 Bd); USB full speed
//! carries one at [`USB_TELEMETRY_HZ`] (every tick at 1 kHz, every 8th at
//! 8 kHz) ([`Interface::telemetry_decimation`]).

use core::sync::atomic::{AtomicU8, Ordering};

/// Telemetry records per second on the UART, at most: 50 Hz.
pub const UART_TELEMETRY_HZ: u32 = 50;
/// Telemetry records per second on USB, at most: 1 kHz.
pub const USB_TELEMETRY_HZ: u32 = 1000;

/// One of the board's links to the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// USART2 (PA2/PA3), 115 200 Bd: the debug / processor-in-the-loop link.
    Uart,
    /// USB CDC-ACM on OTG-FS (PA11/PA12): `/dev/ttyACM0` on the host.
    Usb,
}

impl Interface {
    /// Ticks per telemetry record on this port at a tick of
    /// `tick_rate_hz`: the port's records per second at most
    /// ([`UART_TELEMETRY_HZ`], [`USB_TELEMETRY_HZ`]), at least one tick.
    pub const fn telemetry_decimation(self, tick_rate_hz: u32) -> u32 {
        let hz = match self {
            Interface::Uart => UART_TELEMETRY_HZ,
            Interface::Usb => USB_TELEMETRY_HZ,
        };
        let every = tick_rate_hz / hz;
        if every == 0 {
            1
        } else {
            every
        }
    }

    /// Short name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            Interface::Uart => "uart",
            Interface::Usb => "usb",
        }
    }

    const fn to_u8(self) -> u8 {
        match self {
            Interface::Uart => 0,
            Interface::Usb => 1,
        }
    }

    const fn from_u8(v: u8) -> Self {
        match v {
            1 => Interface::Usb,
            _ => Interface::Uart,
        }
    }
}

/// The host port, shared by the receive interrupts (which set it), the
/// tick (decimation) and the transmit task (routing): one atomic byte, no
/// lock.
#[derive(Debug)]
pub struct HostInterface(AtomicU8);

impl HostInterface {
    /// The UART, until a `Hello` arrives.
    pub const fn new() -> Self {
        Self(AtomicU8::new(Interface::Uart.to_u8()))
    }

    /// A `Hello` (any protocol version: the reply must reach the host that
    /// sent it) arrived on `port`: it is the host port from now on. True
    /// when that changed the port.
    pub fn on_hello(&self, port: Interface) -> bool {
        Interface::from_u8(self.0.swap(port.to_u8(), Ordering::AcqRel)) != port
    }

    /// The current host port.
    pub fn get(&self) -> Interface {
        Interface::from_u8(self.0.load(Ordering::Acquire))
    }
}

impl Default for HostInterface {
    fn default() -> Self {
        Self::new()
    }
}

/// Counts ticks between telemetry records; the period is given at each
/// tick (it follows the host port).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Decimator {
    count: u32,
}

impl Decimator {
    /// Starts counting.
    pub const fn new() -> Self {
        Self { count: 0 }
    }

    /// One tick: true when a record is due, at most every `every` ticks
    /// (0 counts as 1). After a change to a shorter period the next record
    /// is due at once if the count already reached it.
    pub fn due(&mut self, every: u32) -> bool {
        self.count += 1;
        if self.count >= every {
            self.count = 0;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_hello_selects_the_port() {
        let p = HostInterface::new();
        assert_eq!(p.get(), Interface::Uart, "the UART before any Hello");
        assert!(p.on_hello(Interface::Usb));
        assert_eq!(p.get(), Interface::Usb);
        assert!(!p.on_hello(Interface::Usb), "a repeated Hello changes nothing");
        assert_eq!(p.get(), Interface::Usb);
        assert!(p.on_hello(Interface::Uart));
        assert_eq!(p.get(), Interface::Uart);
    }

    fn records_in(ticks: u32, d: &mut Decimator, every: u32) -> u32 {
        (0..ticks).filter(|_| d.due(every)).count() as u32
    }

    #[test]
    fn decimation_follows_the_port() {
        // 1 s of ticks on each port, at 1 and 8 kHz: 50 records a second
        // on the UART, 1000 on USB.
        for rate in [1000, 8000] {
            let mut d = Decimator::new();
            for (port, records) in [
                (Interface::Uart, 50),
                (Interface::Usb, 1000),
                (Interface::Uart, 50),
            ] {
                assert_eq!(
                    records_in(rate, &mut d, port.telemetry_decimation(rate)),
                    records,
                    "{port:?} at {rate} Hz"
                );
            }
        }
        assert_eq!(Interface::Uart.telemetry_decimation(8000), 160);
        assert_eq!(Interface::Usb.telemetry_decimation(500), 1, "at least one tick");
    }

    #[test]
    fn uart_records_are_evenly_spaced_and_a_switch_to_usb_is_immediate() {
        let mut d = Decimator::new();
        let uart = Interface::Uart.telemetry_decimation(1000);
        let due: std::vec::Vec<bool> = (0..45).map(|_| d.due(uart)).collect();
        let at: std::vec::Vec<usize> = due
            .iter()
            .enumerate()
            .filter(|(_, &x)| x)
            .map(|(i, _)| i)
            .collect();
        assert_eq!(at, [19, 39]);
        // 5 ticks into the next UART period: USB sends at the next tick.
        let usb = Interface::Usb.telemetry_decimation(1000);
        assert!(d.due(usb));
        assert!(d.due(usb));
    }

    #[test]
    fn a_zero_period_means_every_tick() {
        let mut d = Decimator::new();
        assert_eq!(records_in(10, &mut d, 0), 10);
    }
}
