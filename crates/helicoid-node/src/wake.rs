//! A wake-up from the loop to a thread that is not real-time: a Linux eventfd. The loop
//! calls [`Wake::notify`] after it hands a result over (one `write(2)`, no allocation, no
//! user-space lock); the ROS thread sleeps in [`Wake::wait`] instead of a fixed poll, so an
//! answer goes out on DDS as soon as it exists.
//!
//! ```
//! use std::time::{Duration, Instant};
//! let wake = helicoid_node::wake::Wake::new().unwrap();
//! assert!(!wake.wait(Duration::from_millis(1)), "nothing notified: times out");
//! wake.clone().notify();
//! let t = Instant::now();
//! assert!(wake.wait(Duration::from_secs(5)));
//! assert!(t.elapsed() < Duration::from_secs(4));
//! ```

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::sync::Arc;
use std::time::Duration;

/// Both ends of one eventfd (clones share it).
#[derive(Clone, Debug)]
pub struct Wake {
    fd: Arc<OwnedFd>,
}

impl Wake {
    /// Creates the eventfd (non-blocking, close-on-exec). Not real-time safe.
    pub fn new() -> std::io::Result<Wake> {
        // SAFETY: plain syscall; the result is checked.
        let fd = unsafe { libc::eventfd(0, libc::EFD_NONBLOCK | libc::EFD_CLOEXEC) };
        if fd < 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: a new descriptor this process owns.
        Ok(Wake {
            fd: Arc::new(unsafe { OwnedFd::from_raw_fd(fd) }),
        })
    }

    /// Wakes the waiting thread (or the next wait). Real-time safe: one `write(2)` of 8 bytes
    /// on a non-blocking eventfd; it never blocks (a counter at its maximum, after 2^64 − 2
    /// unconsumed notifications, only makes the write fail, which is ignored).
    #[inline]
    pub fn notify(&self) {
        let one: u64 = 1;
        // SAFETY: writes 8 bytes from a valid u64 to our descriptor.
        let _ = unsafe { libc::write(self.fd.as_raw_fd(), (&one as *const u64).cast(), 8) };
    }

    /// Sleeps until a [`notify`](Self::notify) or `timeout`; returns whether one came, and
    /// consumes every pending one. Not for the loop: it blocks.
    pub fn wait(&self, timeout: Duration) -> bool {
        if !helicoid_ipc::wait_readable(self.fd.as_raw_fd(), timeout).unwrap_or(false) {
            return false;
        }
        let mut count: u64 = 0;
        // SAFETY: reads 8 bytes into a valid u64 from our descriptor (non-blocking).
        let n = unsafe { libc::read(self.fd.as_raw_fd(), (&mut count as *mut u64).cast(), 8) };
        n == 8 && count > 0
    }
}
