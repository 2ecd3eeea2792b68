//! Sub-millisecond wakeups for vehicles at speed-up.
//!
//! tokio's timer wheel has a resolution of 1 ms and rounds every deadline
//! up to the next tick: a vehicle at `--speedup 50` whose next 20 ms
//! guidance tick is 0.4 ms of wall clock away sleeps 1–4 ms on this
//! machine, so it runs in rounds of 0.05–0.2 s of flight and its client sees (and answers)
//! telemetry in bursts that coarse. On Linux a `timerfd` registered with
//! tokio's reactor wakes within ~0.1–0.2 ms of its deadline (measured here:
//! a 100 µs sleep takes 0.19 ms at the median), so the simulation advances
//! a tick or two at a time and a client streaming 20 Hz of simulation time
//! gets a chance to answer every 0.05 s of flight even at 50×.
//!
//! Elsewhere, or if the timerfd cannot be made, [`Sleeper`] falls back to
//! tokio's timer.

use tokio::time::Instant;

/// The smallest wall-clock interval a precise sleeper waits for: above
/// --speedup 80 (a 20 ms tick in less than this) it batches ticks per
/// wakeup instead of waking for each.
pub const MIN_PRECISE_SLEEP: std::time::Duration = std::time::Duration::from_micros(250);

/// How a vehicle's task waits for its next deadline.
pub enum Sleeper {
    /// tokio's timer (1 ms resolution): real time, where a tick is 20 ms.
    Tokio,
    /// A timerfd (Linux), for speed-ups.
    #[cfg(target_os = "linux")]
    Precise(linux::TimerFd),
}

impl Sleeper {
    /// A precise sleeper if `precise` and the platform has one, else tokio's.
    pub fn new(precise: bool) -> Self {
        #[cfg(target_os = "linux")]
        if precise {
            match linux::TimerFd::new() {
                Ok(t) => return Sleeper::Precise(t),
                Err(e) => tracing::warn!("timerfd unavailable ({e}); using tokio's 1 ms timer"),
            }
        }
        let _ = precise;
        Sleeper::Tokio
    }

    /// Whether wakeups are sub-millisecond.
    pub fn is_precise(&self) -> bool {
        !matches!(self, Sleeper::Tokio)
    }

    /// Sleep until `when` (at once if it has passed). Cancel-safe: a sleep
    /// abandoned by `select!` leaves nothing behind that ends the next one
    /// early (re-arming resets the timer's expiry count).
    pub async fn sleep_until(&self, when: Instant) {
        match self {
            Sleeper::Tokio => tokio::time::sleep_until(when).await,
            #[cfg(target_os = "linux")]
            Sleeper::Precise(t) => {
                let now = Instant::now();
                if when <= now {
                    return;
                }
                let d = (when - now).max(MIN_PRECISE_SLEEP);
                if t.wait(d).await.is_err() {
                    tokio::time::sleep_until(when).await;
                }
            }
        }
    }
}

#[cfg(target_os = "linux")]
mod linux {
    use std::io;
    use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
    use std::time::Duration;

    use tokio::io::unix::AsyncFd;
    use tokio::io::Interest;

    /// A non-blocking one-shot `CLOCK_MONOTONIC` timerfd.
    pub struct TimerFd(AsyncFd<OwnedFd>);

    impl TimerFd {
        pub fn new() -> io::Result<Self> {
            // SAFETY: timerfd_create has no memory preconditions; a
            // non-negative result is a new descriptor we then own.
            let fd = unsafe {
                libc::timerfd_create(
                    libc::CLOCK_MONOTONIC,
                    libc::TFD_NONBLOCK | libc::TFD_CLOEXEC,
                )
            };
            if fd < 0 {
                return Err(io::Error::last_os_error());
            }
            // SAFETY: `fd` is a valid descriptor returned above and owned
            // by nothing else.
            let fd = unsafe { OwnedFd::from_raw_fd(fd) };
            // SAFETY: the OwnedFd is moved into the AsyncFd, which keeps it
            // open (and its as_raw_fd the same) until it is dropped.
            let fd = unsafe { AsyncFd::register_with_interest(fd, Interest::READABLE)? };
            Ok(TimerFd(fd))
        }

        /// Arm the timer for `d` from now and wait for it to expire. `d`
        /// must not be zero (a zero it_value disarms the timer): the
        /// caller's floor is [`super::MIN_PRECISE_SLEEP`].
        pub async fn wait(&self, d: Duration) -> io::Result<()> {
            debug_assert!(!d.is_zero());
            let spec = libc::itimerspec {
                it_interval: libc::timespec {
                    tv_sec: 0,
                    tv_nsec: 0,
                },
                it_value: libc::timespec {
                    tv_sec: d.as_secs() as libc::time_t,
                    tv_nsec: d.subsec_nanos() as libc::c_long,
                },
            };
            let raw = self.0.get_ref().as_raw_fd();
            // SAFETY: `raw` is our open timerfd; `spec` is a valid
            // itimerspec and a null old_value is allowed.
            if unsafe { libc::timerfd_settime(raw, 0, &spec, std::ptr::null_mut()) } < 0 {
                return Err(io::Error::last_os_error());
            }
            loop {
                let mut guard = self.0.readable().await?;
                let read = guard.try_io(|fd| {
                    let mut buf = [0u8; 8];
                    // SAFETY: reading 8 bytes into an 8-byte buffer from
                    // our timerfd (non-blocking).
                    let n = unsafe {
                        libc::read(fd.get_ref().as_raw_fd(), buf.as_mut_ptr().cast(), buf.len())
                    };
                    if n < 0 {
                        Err(io::Error::last_os_error())
                    } else {
                        Ok(())
                    }
                });
                match read {
                    Ok(r) => return r,
                    // Readiness was stale (an earlier, abandoned arming):
                    // cleared by try_io; wait again.
                    Err(_would_block) => continue,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[tokio::test]
    async fn precise_sleep_is_not_rounded_to_milliseconds() {
        let s = Sleeper::new(true);
        if !s.is_precise() {
            return; // not Linux: nothing precise to test
        }
        // The median of many 300 µs sleeps: tokio's wheel would give >= 1 ms.
        let mut xs = Vec::new();
        for _ in 0..200 {
            let t0 = Instant::now();
            s.sleep_until(t0 + Duration::from_micros(300)).await;
            xs.push(t0.elapsed().as_secs_f64());
        }
        xs.sort_by(f64::total_cmp);
        let median = xs[xs.len() / 2];
        assert!(xs[0] >= 300e-6, "woke early: {:.6} s", xs[0]);
        assert!(median < 0.9e-3, "median {median:.6} s");
    }

    #[tokio::test]
    async fn an_abandoned_sleep_does_not_end_the_next_early() {
        let s = Sleeper::new(true);
        // Arm a 300 µs sleep and abandon it (the sleeper is polled first,
        // so armed, then the ready branch wins), let it expire unread...
        tokio::select! {
            biased;
            _ = s.sleep_until(Instant::now() + Duration::from_micros(300)) => {
                panic!("a 300 µs sleep ended at once")
            }
            _ = std::future::ready(()) => {}
        }
        tokio::time::sleep(Duration::from_millis(2)).await;
        // ...then the next one still lasts its full length.
        let t0 = Instant::now();
        s.sleep_until(t0 + Duration::from_millis(5)).await;
        assert!(
            t0.elapsed() >= Duration::from_millis(5),
            "{:?}",
            t0.elapsed()
        );
    }
}
