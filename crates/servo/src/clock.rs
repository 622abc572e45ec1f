//! Monotonic clocks. The player and the emulator share one so a test can run a 60-s dance
//! faster than real time with [`VirtualClock`], while a real run sleeps to absolute
//! deadlines on [`RealClock`].

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

pub trait Clock: Send + Sync {
    /// Time since the clock's origin.
    fn now(&self) -> Duration;
    /// Block until `now() >= t`; returns immediately when already past.
    fn sleep_until(&self, t: Duration);
}

/// `Instant`-based clock. Sleeps coarsely, then spins the last stretch: the OS timer on this
/// kind of VM overshoots by a millisecond or more.
#[derive(Debug, Clone, Copy)]
pub struct RealClock {
    origin: Instant,
}

impl RealClock {
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for RealClock {
    fn default() -> Self {
        Self::new()
    }
}

const SPIN: Duration = Duration::from_micros(300);

impl Clock for RealClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
    fn sleep_until(&self, t: Duration) {
        let deadline = self.origin + t;
        loop {
            let now = Instant::now();
            if now >= deadline {
                return;
            }
            let left = deadline - now;
            if left > SPIN {
                std::thread::sleep(left - SPIN);
            } else {
                std::hint::spin_loop();
            }
        }
    }
}

/// A clock that only moves when someone sleeps: `sleep_until(t)` jumps to `t`.
#[derive(Debug, Default)]
pub struct VirtualClock {
    nanos: AtomicU64,
}

impl VirtualClock {
    pub fn new() -> Self {
        Self::default()
    }
}

impl Clock for VirtualClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.nanos.load(Ordering::SeqCst))
    }
    fn sleep_until(&self, t: Duration) {
        self.nanos.fetch_max(t.as_nanos() as u64, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn virtual_clock_jumps_and_never_goes_back() {
        let c = VirtualClock::new();
        c.sleep_until(Duration::from_millis(20));
        assert_eq!(c.now(), Duration::from_millis(20));
        c.sleep_until(Duration::from_millis(5));
        assert_eq!(c.now(), Duration::from_millis(20));
    }

    #[test]
    fn real_clock_sleeps_at_least_until_deadline() {
        let c = RealClock::new();
        let t = c.now() + Duration::from_millis(3);
        c.sleep_until(t);
        assert!(c.now() >= t);
    }
}
