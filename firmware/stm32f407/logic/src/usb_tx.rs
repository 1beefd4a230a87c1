//! The USB transmit queue: whole frames in, bulk IN packets of at most
//! [`PACKET`] bytes out (USB 2.0 §5.8.3: a full-speed bulk endpoint's
//! maximum packet size is 8, 16, 32 or 64 bytes; CDC-ACM uses 64).
//!
//! Frames are COBS-delimited, so they need no alignment to packets: the
//! queue is one byte stream cut into packets as the endpoint frees up, a
//! packet holding the end of one frame and the start of the next. A bulk
//! transfer ends with a packet shorter than the maximum (§5.8.3): when the
//! queue runs empty right after a full packet, a zero-length packet
//! follows, so that the host's read completes at once instead of waiting
//! for more data (Linux's cdc-acm reads in 128-byte requests).
//!
//! Whole frames or nothing: a frame that does not fit is dropped and
//! counted (a partial frame would only cost the host a resynchronisation).
//! While the port is closed (not configured by a host: unplugged, reset,
//! suspended) frames are refused and what was queued is discarded, so a
//! new session never starts with stale records.

/// Maximum packet size of the CDC-ACM data endpoints, bytes.
pub const PACKET: usize = 64;

/// The queue: a byte ring and the packet state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UsbTxQueue<const N: usize> {
    ring: [u8; N],
    head: usize,
    len: usize,
    /// The last packet was full and emptied the queue: a zero-length
    /// packet ends the transfer.
    zlp_due: bool,
    open: bool,
    dropped_frames: u32,
    discarded_bytes: u32,
}

impl<const N: usize> UsbTxQueue<N> {
    /// An empty, closed queue.
    pub const fn new() -> Self {
        Self {
            ring: [0; N],
            head: 0,
            len: 0,
            zlp_due: false,
            open: false,
            dropped_frames: 0,
            discarded_bytes: 0,
        }
    }

    /// Opens (the host configured the device) or closes the port. Closing
    /// discards what is queued (counted in [`UsbTxQueue::discarded_bytes`]).
    pub fn set_open(&mut self, open: bool) {
        if !open && self.open {
            self.discarded_bytes = self.discarded_bytes.wrapping_add(self.len as u32);
            self.head = 0;
            self.len = 0;
            self.zlp_due = false;
        }
        self.open = open;
    }

    /// True while a host has the device configured.
    pub fn is_open(&self) -> bool {
        self.open
    }

    /// Appends the whole `frame`, or nothing (counted) when the port is
    /// closed or the frame does not fit. Empty frames are ignored (true).
    pub fn push_frame(&mut self, frame: &[u8]) -> bool {
        if frame.is_empty() {
            return true;
        }
        if !self.open || frame.len() > N - self.len {
            self.dropped_frames = self.dropped_frames.wrapping_add(1);
            return false;
        }
        for (k, &b) in frame.iter().enumerate() {
            self.ring[(self.head + self.len + k) % N] = b;
        }
        self.len += frame.len();
        true
    }

    /// The next packet, copied into `out`: its length (0 for the
    /// zero-length packet that ends a transfer), or `None` when there is
    /// nothing to send. The packet stays queued until [`UsbTxQueue::sent`]:
    /// if the endpoint is busy, the same packet is offered again.
    pub fn packet(&self, out: &mut [u8; PACKET]) -> Option<usize> {
        if self.len == 0 {
            return self.zlp_due.then_some(0);
        }
        let n = self.len.min(PACKET);
        for (k, slot) in out.iter_mut().take(n).enumerate() {
            *slot = self.ring[(self.head + k) % N];
        }
        Some(n)
    }

    /// The endpoint accepted the packet of `n` bytes from
    /// [`UsbTxQueue::packet`]: drop them from the queue.
    pub fn sent(&mut self, n: usize) {
        let n = n.min(self.len);
        self.head = (self.head + n) % N;
        self.len -= n;
        self.zlp_due = n == PACKET && self.len == 0;
    }

    /// Bytes queued.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is queued (a zero-length packet may still be due).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Frames refused (queue full or port closed).
    pub fn dropped_frames(&self) -> u32 {
        self.dropped_frames
    }

    /// Queued bytes discarded when the port closed.
    pub fn discarded_bytes(&self) -> u32 {
        self.discarded_bytes
    }
}

impl<const N: usize> Default for UsbTxQueue<N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    /// Sends every packet the queue offers; the packet lengths and the
    /// bytes in order.
    fn drain<const N: usize>(q: &mut UsbTxQueue<N>) -> (Vec<usize>, Vec<u8>) {
        let mut buf = [0u8; PACKET];
        let (mut lens, mut bytes) = (Vec::new(), Vec::new());
        while let Some(n) = q.packet(&mut buf) {
            lens.push(n);
            bytes.extend_from_slice(&buf[..n]);
            q.sent(n);
        }
        (lens, bytes)
    }

    fn open<const N: usize>() -> UsbTxQueue<N> {
        let mut q = UsbTxQueue::<N>::new();
        q.set_open(true);
        q
    }

    #[test]
    fn frames_are_cut_into_full_packets_and_a_short_last_one() {
        let mut q = open::<256>();
        let a: Vec<u8> = (1..=100).collect();
        let b: Vec<u8> = (101..=150).collect();
        assert!(q.push_frame(&a) && q.push_frame(&b));
        let (lens, bytes) = drain(&mut q);
        assert_eq!(lens, [64, 64, 22], "150 bytes: two full packets, one short");
        assert_eq!(bytes, [a, b].concat());
        assert!(q.is_empty());
    }

    #[test]
    fn a_transfer_ending_on_a_full_packet_gets_a_zero_length_packet() {
        let mut q = open::<256>();
        assert!(q.push_frame(&[7; 128]));
        let (lens, _) = drain(&mut q);
        assert_eq!(lens, [64, 64, 0]);
        let (lens, _) = drain(&mut q);
        assert!(lens.is_empty(), "one zero-length packet, not a stream of them");
    }

    #[test]
    fn data_queued_before_the_zero_length_packet_continues_the_transfer() {
        let mut q = open::<256>();
        assert!(q.push_frame(&[1; 64]));
        let mut buf = [0u8; PACKET];
        assert_eq!(q.packet(&mut buf), Some(64));
        q.sent(64);
        assert!(q.push_frame(&[2; 10]));
        let (lens, bytes) = drain(&mut q);
        assert_eq!(lens, [10], "the short data packet ends the transfer");
        assert_eq!(bytes, [2; 10]);
    }

    #[test]
    fn a_busy_endpoint_gets_the_same_packet_again() {
        let mut q = open::<256>();
        let a: Vec<u8> = (0..70).collect();
        assert!(q.push_frame(&a));
        let (mut first, mut again) = ([0u8; PACKET], [0u8; PACKET]);
        assert_eq!(q.packet(&mut first), Some(64));
        // write_packet returned WouldBlock: nothing is marked sent.
        assert_eq!(q.packet(&mut again), Some(64));
        assert_eq!(first, again);
        q.sent(64);
        assert_eq!(q.packet(&mut again), Some(6));
        assert_eq!(&again[..6], &a[64..]);
    }

    #[test]
    fn whole_frames_or_nothing_and_a_closed_port_refuses() {
        let mut q = UsbTxQueue::<100>::new();
        assert!(!q.push_frame(&[1; 10]), "closed before a host configures it");
        assert_eq!(q.dropped_frames(), 1);
        q.set_open(true);
        assert!(q.push_frame(&[1; 60]));
        assert!(!q.push_frame(&[2; 41]), "does not fit: dropped whole");
        assert!(q.push_frame(&[3; 40]));
        assert_eq!((q.len(), q.dropped_frames()), (100, 2));
        assert!(q.push_frame(&[]), "an empty frame is ignored");
        q.set_open(false);
        assert_eq!((q.len(), q.discarded_bytes()), (0, 100));
        assert_eq!(drain(&mut q).0, Vec::<usize>::new());
        q.set_open(false);
        assert_eq!(q.discarded_bytes(), 100, "closing twice discards once");
    }

    /// 1000 ticks of the board's USB stream (one `State` of at most 97
    /// bytes and one `Telemetry` of ≈ 110 bytes on the wire each tick, the
    /// sizes of the top-level README) through a 1024-byte queue, with a
    /// host that takes at most `packets_per_frame` packets each 1 ms frame
    /// (a tick): frames dropped, and the deepest the queue got.
    fn stream_1khz(packets_per_frame: usize) -> (u32, usize) {
        let mut q = open::<1024>();
        let mut buf = [0u8; PACKET];
        let mut deepest = 0;
        for _ in 0..1000 {
            q.push_frame(&[0x11; 97]);
            q.push_frame(&[0x22; 110]);
            deepest = deepest.max(q.len());
            for _ in 0..packets_per_frame {
                let Some(n) = q.packet(&mut buf) else { break };
                q.sent(n);
            }
        }
        (q.dropped_frames(), deepest)
    }

    #[test]
    fn four_packets_a_frame_carry_state_and_telemetry_every_tick() {
        // 207 bytes a tick need 3.2 packets: 4 a frame keep up, the queue
        // never holds more than two ticks' worth.
        let (dropped, deepest) = stream_1khz(4);
        assert_eq!(dropped, 0);
        assert!(deepest <= 2 * 207, "queue depth {deepest}");
        // Full speed allows up to 19 bulk packets a frame (USB 2.0 §5.8.4).
        assert_eq!(stream_1khz(19), (0, 207));
        // 3 packets (192 bytes) a frame fall behind: the queue fills and
        // whole frames are dropped.
        assert!(stream_1khz(3).0 > 0);
    }

    #[test]
    fn a_stream_through_the_wrapping_ring_arrives_intact() {
        const N: usize = 300;
        let mut q = open::<N>();
        let mut lcg = 12_345u32;
        let mut value = 0u8;
        let (mut accepted, mut sent) = (Vec::new(), Vec::new());
        let mut buf = [0u8; PACKET];
        let mut saw_zlp = false;
        for _ in 0..20_000 {
            lcg = lcg.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            if lcg >> 31 == 0 {
                let len = 1 + (lcg >> 16) as usize % 130;
                let frame: Vec<u8> = (0..len)
                    .map(|_| {
                        value = value.wrapping_add(1);
                        value
                    })
                    .collect();
                if q.push_frame(&frame) {
                    accepted.extend_from_slice(&frame);
                }
            } else if let Some(n) = q.packet(&mut buf) {
                assert!(n <= PACKET);
                saw_zlp |= n == 0;
                sent.extend_from_slice(&buf[..n]);
                q.sent(n);
            }
        }
        sent.extend(drain(&mut q).1);
        assert!(q.dropped_frames() > 0, "the test must fill the queue");
        assert!(saw_zlp, "the test must end a transfer on a full packet");
        assert_eq!(sent, accepted);
    }
}
