//! The USB link: a CDC-ACM serial device on OTG-FS (PA11 = D−, PA12 = D+,
//! the Discovery's micro-USB connector CN5), `/dev/ttyACM0` on a Linux
//! host. The same `delta-proto` frames as the UART, in 64-byte bulk
//! packets ([`delta_board_logic::usb_tx`]); which link carries the session
//! is [`delta_board_logic::port`]'s rule (the last `Hello`).
//!
//! * Stack: `usb-device` + `usbd-serial`'s [`CdcAcmClass`] on the HAL's
//!   `otg_fs::UsbBus` (the `synopsys-usb-otg` driver). The class is used
//!   directly, not `usbd_serial::SerialPort`: the board's own queue admits
//!   whole frames only and cuts them into packets itself.
//! * Identity: VID:PID [`VID`]:[`PID`] (pid.codes' test PID, 1209:0001:
//!   for development only; a released device takes its own PID from
//!   pid.codes, which grants them to open-source hardware), manufacturer
//!   and product strings [`MANUFACTURER`] / [`PRODUCT`], self-powered.
//! * Clock: the OTG-FS core needs 48 MHz ±0.25 % from the main PLL's Q
//!   output (RM0090 §7.2.3); `clocks.rs` sets it exactly and [`setup`] is
//!   only called when the clock tree reports exactly [`USB_CLOCK_HZ`] and
//!   runs from the crystal (a board that fell back to the HSI, ±1 %, has
//!   no USB and says so at boot; the UART still works).
//! * VBUS sensing off: the driver sets GCCFG.NOVBUSSENS (RM0090 §34.16.1),
//!   so the core assumes VBUS and connects its D+ pull-up as soon as the
//!   firmware runs; PA9 (wired to CN5's VBUS on the Discovery) is not
//!   used. An unplug shows as a suspend (no start-of-frame for 3 ms): the
//!   device leaves the Configured state, the transmit queue closes, and the
//!   controller sees link silence (its link watchdog faults an active
//!   session).
//! * Memory: no allocation. The endpoint buffers are a static array of
//!   [`EP_MEMORY_WORDS`] words (the driver keeps one packet per OUT
//!   endpoint there: control and data, 64 bytes each); the bus allocator
//!   and the array are `init`'s local resources (`&'static mut`).
//! * Timing: the interrupt runs below the tick. The driver reads and
//!   writes the FIFOs inside short critical sections (one packet, ≤ 16
//!   words, per access), so the tick can be delayed by a few µs at most;
//!   nothing here waits for the host.

use delta_board_logic::usb_tx::{UsbTxQueue, PACKET};
use stm32f4xx_hal::otg_fs::{UsbBus, UsbBusType, USB};
use usb_device::bus::UsbBusAllocator;
use usb_device::device::{StringDescriptors, UsbDevice, UsbDeviceBuilder, UsbDeviceState, UsbVidPid};
use usbd_serial::{CdcAcmClass, USB_CLASS_CDC};

/// pid.codes' vendor ID.
pub const VID: u16 = 0x1209;
/// pid.codes' test product ID (development only).
pub const PID: u16 = 0x0001;
/// The manufacturer string descriptor.
pub const MANUFACTURER: &str = "delta-haptics";
/// The product string descriptor.
pub const PRODUCT: &str = "delta-haptics";
/// The clock the OTG-FS core needs, Hz.
pub const USB_CLOCK_HZ: u32 = 48_000_000;
/// Endpoint buffer memory, words: two OUT endpoints (control, data) of at
/// most 64 bytes = 32 words, doubled for margin.
pub const EP_MEMORY_WORDS: usize = 64;
/// Transmit queue, bytes: ≈ 5 ticks of telemetry + `State` at 1 kHz
/// (≈ 200 bytes a tick), 16 full packets.
pub const TX_QUEUE: usize = 1024;

/// The endpoint buffer memory handed to the driver.
pub type EpMemory = [u32; EP_MEMORY_WORDS];
/// The bus allocator (lives in a static for the device's lifetime).
pub type Bus = UsbBusAllocator<UsbBusType>;
/// The transmit queue shared by the telemetry task and the interrupt.
pub type UsbTx = UsbTxQueue<TX_QUEUE>;

/// The device and its CDC-ACM class (owned by the USB interrupt).
pub struct UsbPort {
    device: UsbDevice<'static, UsbBusType>,
    class: CdcAcmClass<'static, UsbBusType>,
    packet: [u8; PACKET],
}

impl core::fmt::Debug for UsbPort {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("UsbPort").finish_non_exhaustive()
    }
}

/// Builds the bus, the CDC-ACM class and the device, and connects (the
/// host enumerates it once the cable is in).
pub fn setup(usb: USB, ep_memory: &'static mut EpMemory, bus: &'static mut Option<Bus>) -> UsbPort {
    let bus: &'static Bus = bus.insert(UsbBus::new(usb, ep_memory));
    let class = CdcAcmClass::new(bus, PACKET as u16);
    let strings = StringDescriptors::default()
        .manufacturer(MANUFACTURER)
        .product(PRODUCT);
    let device = match UsbDeviceBuilder::new(bus, UsbVidPid(VID, PID))
        .device_class(USB_CLASS_CDC)
        .self_powered(true)
        .strings(&[strings])
    {
        Ok(builder) => builder.build(),
        // One language only: the builder refuses more than 16.
        Err(_) => defmt::panic!("USB string descriptors refused"),
    };
    UsbPort {
        device,
        class,
        packet: [0; PACKET],
    }
}

impl UsbPort {
    /// Services the bus (enumeration, control requests, endpoint events);
    /// true while a host has the device configured.
    pub fn service(&mut self) -> bool {
        self.device.poll(&mut [&mut self.class]);
        self.device.state() == UsbDeviceState::Configured
    }

    /// Hands every byte received so far to `sink`: the packets waiting in
    /// the driver's buffer (one per OUT endpoint, so the loop is bounded
    /// by the hardware). The number of bytes.
    pub fn receive(&mut self, mut sink: impl FnMut(u8)) -> usize {
        let mut total = 0;
        let mut buf = [0u8; PACKET];
        while let Ok(n) = self.class.read_packet(&mut buf) {
            if n == 0 {
                break;
            }
            buf.iter().take(n).for_each(|&b| sink(b));
            total += n;
        }
        total
    }

    /// Opens or closes `queue` with the device's state and hands the
    /// endpoint the next packet when it is free (one packet in flight: the
    /// IN-complete interrupt sends the next). True when a packet went out.
    pub fn transmit(&mut self, configured: bool, queue: &mut UsbTx) -> bool {
        queue.set_open(configured);
        let Some(n) = queue.packet(&mut self.packet) else {
            return false;
        };
        match self.class.write_packet(self.packet.get(..n).unwrap_or_default()) {
            Ok(_) => {
                queue.sent(n);
                true
            }
            // WouldBlock: the previous packet is still in the FIFO; other
            // errors (not configured yet): the packet stays queued.
            Err(_) => false,
        }
    }
}
