//! The vehicle's UDP sockets: a receive buffer large enough for bursts, and
//! the count of datagrams the kernel dropped because it was full.
//!
//! A datagram the kernel drops never reaches the vehicle's own counters
//! ([`crate::sitl::wire::RxStats`]). Linux counts them per socket in the
//! `drops` column of `/proc/net/udp{,6}`; [`kernel_drops`] reads that, so
//! the vehicle's SYS_STATUS `errors_comm` and its run report include them.
//! On other Unixes every function here answers `None` (and asks for no
//! buffer).

use std::collections::BTreeMap;
use std::os::fd::AsRawFd;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Receive buffer asked for on every vehicle socket, bytes. Linux caps
/// `SO_RCVBUF` at `net.core.rmem_max` (and doubles it for bookkeeping);
/// `SO_RCVBUFFORCE` (root, `CAP_NET_ADMIN`) is tried first and is not capped.
pub const RECEIVE_BUFFER: usize = 4 << 20;

/// Ask for a receive buffer of `bytes` on `sock`; the size the kernel
/// granted (as `SO_RCVBUF` reports it), or `None` if it could not be read.
pub fn enlarge_receive_buffer(sock: &impl AsRawFd, bytes: usize) -> Option<usize> {
    #[cfg(target_os = "linux")]
    {
        let fd = sock.as_raw_fd();
        let v: libc::c_int = bytes.min(libc::c_int::MAX as usize) as libc::c_int;
        let len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
        let set = |opt| {
            // SAFETY: fd is an open socket borrowed for the call; the option
            // value is a c_int of the stated length.
            unsafe {
                libc::setsockopt(
                    fd,
                    libc::SOL_SOCKET,
                    opt,
                    (&v as *const libc::c_int).cast(),
                    len,
                )
            }
        };
        if set(libc::SO_RCVBUFFORCE) != 0 {
            let _ = set(libc::SO_RCVBUF);
        }
        receive_buffer(sock)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (sock, bytes);
        None
    }
}

/// The socket's receive buffer as `SO_RCVBUF` reports it, bytes.
pub fn receive_buffer(sock: &impl AsRawFd) -> Option<usize> {
    #[cfg(target_os = "linux")]
    {
        let mut got: libc::c_int = 0;
        let mut len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
        // SAFETY: the fd is an open socket borrowed for the call; `got` and
        // `len` are valid for writing and `len` is got's size.
        let r = unsafe {
            libc::getsockopt(
                sock.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_RCVBUF,
                (&mut got as *mut libc::c_int).cast(),
                &mut len,
            )
        };
        (r == 0).then_some(got.max(0) as usize)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = sock;
        None
    }
}

/// Datagrams the kernel dropped on `sock` (receive buffer full) since it
/// was opened: the socket's `drops` in `/proc/net/udp` or `/proc/net/udp6`,
/// read now. `None` where that is not available.
pub fn kernel_drops(sock: &impl AsRawFd) -> Option<u64> {
    kernel_drops_of(socket_inode(sock)?, Duration::ZERO)
}

/// The socket's inode (its key in `/proc/net/udp`); `None` off Linux.
pub fn socket_inode(sock: &impl AsRawFd) -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::MetadataExt;
        Some(
            std::fs::metadata(format!("/proc/self/fd/{}", sock.as_raw_fd()))
                .ok()?
                .ino(),
        )
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = sock;
        None
    }
}

/// The kernel's UDP tables as last read: when, and drops by inode.
#[derive(Debug, Default)]
pub struct DropTable {
    at: Option<Instant>,
    drops: BTreeMap<u64, u64>,
}

impl DropTable {
    /// An empty table (read on first use).
    pub const fn new() -> Self {
        Self {
            at: None,
            drops: BTreeMap::new(),
        }
    }

    /// The drops of the socket with inode `ino` from a reading at most
    /// `max_age` old (read again only when older: a socket not in a fresh
    /// reading, or tables that cannot be read, cost no further reads).
    pub fn get(&mut self, ino: u64, max_age: Duration) -> Option<u64> {
        if !cfg!(target_os = "linux") {
            return None;
        }
        if self.at.is_some_and(|at| at.elapsed() <= max_age) {
            return self.drops.get(&ino).copied();
        }
        // The kernel writes a table a page per read(), and a socket can be
        // skipped while other sockets open and close between two pages:
        // look again if it was not there.
        for _ in 0..4 {
            self.drops.clear();
            for p in ["/proc/net/udp", "/proc/net/udp6"] {
                if let Ok(text) = std::fs::read_to_string(p) {
                    parse_drops(&text, &mut self.drops);
                }
            }
            self.at = Some(Instant::now());
            if let Some(d) = self.drops.get(&ino) {
                return Some(*d);
            }
        }
        None
    }
}

/// The process's table: one reading serves every vehicle socket (a reading
/// costs ~150 bytes of text per UDP socket in the system, and 150 vehicles
/// have 300).
static TABLE: Mutex<DropTable> = Mutex::new(DropTable::new());

/// [`kernel_drops`] of the socket with inode `ino`, from the process's
/// table read at most `max_age` ago.
pub fn kernel_drops_of(ino: u64, max_age: Duration) -> Option<u64> {
    TABLE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get(ino, max_age)
}

/// Every socket's `drops` in a `/proc/net/udp` table, by inode.
fn parse_drops(table: &str, into: &mut BTreeMap<u64, u64>) {
    // sl local rem st tx:rx tr:when retrnsmt uid timeout inode ref pointer drops
    for line in table.lines().skip(1) {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < 13 {
            continue;
        }
        if let (Ok(ino), Ok(d)) = (f[9].parse(), f[12].parse()) {
            into.insert(ino, d);
        }
    }
}

/// The `drops` of the socket with inode `ino` in a `/proc/net/udp` table.
#[cfg(test)]
fn drops_for_inode(table: &str, ino: u64) -> Option<u64> {
    let mut t = BTreeMap::new();
    parse_drops(table, &mut t);
    t.get(&ino).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_drops_column() {
        let table = "   sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode ref pointer drops\n\
             \x20 1: 0100007F:3896 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 4242 2 0000000000000000 0\n\
             \x20 2: 0100007F:38D6 00000000:0000 07 00000000:00034000 00:00000000 00000000     0        0 4343 2 0000000000000000 17\n";
        assert_eq!(drops_for_inode(table, 4343), Some(17));
        assert_eq!(drops_for_inode(table, 4242), Some(0));
        assert_eq!(drops_for_inode(table, 99), None);
        assert_eq!(drops_for_inode("header only\n", 4343), None);
    }

    /// A socket nobody reads, sent more than its buffer holds: the kernel
    /// drops the rest, and `kernel_drops` sees exactly what did not arrive.
    #[cfg(target_os = "linux")]
    #[test]
    fn counts_what_the_kernel_dropped() {
        let rx = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind rx");
        let tx = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind tx");
        assert_eq!(kernel_drops(&rx), Some(0));
        let to = rx.local_addr().expect("addr");
        let sent = 3000;
        for _ in 0..sent {
            // 1 kB each: ~3 MB of buffer accounting, beyond the default.
            tx.send_to(&[0u8; 1000], to).expect("send");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
        let dropped = kernel_drops(&rx).expect("drops readable");
        rx.set_nonblocking(true).expect("nonblocking");
        let mut buf = [0u8; 2000];
        let mut got = 0u64;
        while rx.recv_from(&mut buf).is_ok() {
            got += 1;
        }
        assert!(dropped > 0, "nothing dropped ({got} received)");
        assert_eq!(got + dropped, sent, "received {got} + dropped {dropped}");
    }

    /// A reading younger than `max_age` serves the next question; an
    /// older one is read again.
    #[cfg(target_os = "linux")]
    #[test]
    fn one_reading_serves_until_it_is_too_old() {
        let rx = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind rx");
        let tx = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind tx");
        let ino = socket_inode(&rx).expect("inode");
        let to = rx.local_addr().expect("addr");
        let burst = || {
            for _ in 0..1000 {
                tx.send_to(&[0u8; 1000], to).expect("send");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        burst();
        let mut table = DropTable::new();
        let first = table.get(ino, Duration::ZERO).expect("drops");
        assert!(first > 0);
        burst();
        assert_eq!(table.get(ino, Duration::from_secs(3600)), Some(first));
        let fresh = table.get(ino, Duration::ZERO).expect("drops");
        assert!(
            fresh > first,
            "second burst dropped nothing: {first} -> {fresh}"
        );
        // The process-wide table agrees with a fresh reading.
        assert_eq!(kernel_drops(&rx), Some(fresh));
    }

    /// The same burst into a default and an enlarged socket: the enlarged
    /// one drops less, and nothing at all when it got megabytes.
    #[cfg(target_os = "linux")]
    #[test]
    fn enlarged_buffer_holds_a_burst() {
        let plain = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind plain");
        let big = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind big");
        let default = receive_buffer(&plain).expect("SO_RCVBUF readable");
        let granted = enlarge_receive_buffer(&big, RECEIVE_BUFFER).expect("SO_RCVBUF readable");
        assert!(granted > default, "granted {granted} <= default {default}");
        let tx = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind tx");
        // ~600 kB of payload: beyond the usual 208 kB default.
        for _ in 0..600 {
            for s in [&plain, &big] {
                tx.send_to(&[0u8; 1000], s.local_addr().expect("addr"))
                    .expect("send");
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
        let (dp, db) = (kernel_drops(&plain), kernel_drops(&big));
        let (dp, db) = (dp.expect("drops"), db.expect("drops"));
        assert!(dp > 0, "default {default} B held 600 kB");
        assert!(db < dp, "enlarged ({granted} B) dropped {db}, default {dp}");
        if granted >= 2 << 20 {
            assert_eq!(db, 0, "enlarged ({granted} B) dropped {db}");
        }
    }
}
