//! How a subscriber waits for the next sample of a periodic service (scan lines come every scan
//! period): three ways, traded between latency and CPU.
//!
//! - [`WaitMode::Event`]: sleep on the service's event until the publisher notifies. No CPU while
//!   waiting; the latency is the operating system's wake-up, which on a busy 2-core machine has a
//!   tail of a few hundred µs (the woken thread waits for a core).
//! - [`WaitMode::Spin`]: poll without sleeping. The latency is a cache miss (a few µs), at the
//!   cost of a whole core.
//! - [`WaitMode::Predict`]: sleep on the event until `margin` before the next sample is due (the
//!   spacing of the last samples says when), then poll until it comes. Spin latency for about
//!   `margin / period` of a core; if a sample is late by more than a period it falls back to the
//!   event, so a stalled publisher costs no CPU.
//!
//! The waiter knows nothing of the payload: `poll` takes what has arrived and says whether
//! anything did.

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::ipc;
use std::time::{Duration, Instant};

/// How to wait; see the [module docs](self).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitMode {
    /// Sleep on the event.
    Event,
    /// Poll all the time.
    Spin,
    /// Sleep until `margin` before the next sample is due, then poll.
    Predict {
        /// How early to start polling.
        margin: Duration,
    },
}

impl WaitMode {
    /// `event`, `spin`, or `predict` (1 ms margin) / `predict:MICROS`.
    pub fn parse(s: &str) -> Option<WaitMode> {
        match s {
            "event" => Some(WaitMode::Event),
            "spin" => Some(WaitMode::Spin),
            "predict" => Some(WaitMode::Predict {
                margin: Duration::from_millis(1),
            }),
            _ => s
                .strip_prefix("predict:")
                .and_then(|us| us.parse::<u64>().ok())
                .map(|us| WaitMode::Predict {
                    margin: Duration::from_micros(us),
                }),
        }
    }
}

/// Waits in one [`WaitMode`], learning the samples' spacing.
#[derive(Debug, Clone)]
pub struct Waiter {
    mode: WaitMode,
    last: Option<Instant>,
    /// The last spacings between samples (bursts left out).
    gaps: std::collections::VecDeque<Duration>,
    /// Their median: the period the next sample is expected after.
    period: Option<Duration>,
}

impl Waiter {
    /// A waiter that has seen no sample.
    pub fn new(mode: WaitMode) -> Self {
        Waiter {
            mode,
            last: None,
            gaps: std::collections::VecDeque::with_capacity(GAPS),
            period: None,
        }
    }

    /// Waits up to `timeout` until `poll` takes something; true if it did.
    pub fn wait(
        &mut self,
        listener: &Listener<ipc::Service>,
        mut poll: impl FnMut() -> bool,
        timeout: Duration,
    ) -> bool {
        let start = Instant::now();
        let end = start + timeout;
        let got = poll()
            || match self.mode {
                WaitMode::Spin => spin_until(&mut poll, end),
                WaitMode::Event => {
                    let _ = listener.timed_wait(|_| {}, timeout);
                    poll()
                }
                WaitMode::Predict { margin } => match (self.last, self.period) {
                    (Some(last), Some(period)) => {
                        let due = last + period;
                        let wake = due.checked_sub(margin).unwrap_or(start).min(end);
                        // The samples taken by polling left their notifications pending; they
                        // would end the sleep at once and make this a spin (a whole core).
                        let _ = listener.try_wait(|_| {});
                        // Sleep until just before it is due (or until it comes early), then poll
                        // until a period late, then sleep on the event again.
                        sleep_until(listener, &mut poll, wake)
                            || spin_until(&mut poll, (due + period).min(end))
                            || wait_event(listener, &mut poll, end)
                    }
                    _ => wait_event(listener, &mut poll, end),
                },
            };
        if got {
            self.arrived(Instant::now());
        }
        got
    }

    fn arrived(&mut self, now: Instant) {
        if let Some(last) = self.last {
            let gap = now - last;
            // Several samples can come at once (a burst after a stall): those say nothing of the
            // period, nor does one a fifth of the usual spacing.
            let burst =
                gap < Duration::from_micros(200) || self.period.is_some_and(|p| gap < p / 5);
            if !burst {
                if self.gaps.len() == GAPS {
                    self.gaps.pop_front();
                }
                self.gaps.push_back(gap);
                let mut sorted: Vec<Duration> = self.gaps.iter().copied().collect();
                sorted.sort();
                self.period = Some(sorted[sorted.len() / 2]);
            }
        }
        self.last = Some(now);
    }
}

/// How many spacings the period is the median of: robust to a late or early sample.
const GAPS: usize = 15;

fn spin_until(poll: &mut impl FnMut() -> bool, end: Instant) -> bool {
    while Instant::now() < end {
        if poll() {
            return true;
        }
        std::hint::spin_loop();
    }
    false
}

/// Sleeps until `wake`; true as soon as a notification brings a sample before then.
///
/// The event's timeout runs on scheduler ticks (a 19 ms wait on this machine's 250 Hz kernel
/// ends at 20 ms, after the sample it was meant to precede), so it sleeps on the event only to a
/// tick before `wake`, and the rest on a high-resolution sleep.
fn sleep_until(
    listener: &Listener<ipc::Service>,
    poll: &mut impl FnMut() -> bool,
    wake: Instant,
) -> bool {
    loop {
        let now = Instant::now();
        if now >= wake {
            return false;
        }
        let left = wake - now;
        if left <= EVENT_TIMEOUT_SLACK {
            std::thread::sleep(left);
            return poll();
        }
        let _ = listener.timed_wait(|_| {}, left - EVENT_TIMEOUT_SLACK);
        if poll() {
            return true;
        }
    }
}

/// How late an event wait's timeout can end: more than a scheduler tick (4 ms at 250 Hz).
const EVENT_TIMEOUT_SLACK: Duration = Duration::from_millis(5);

fn wait_event(
    listener: &Listener<ipc::Service>,
    poll: &mut impl FnMut() -> bool,
    end: Instant,
) -> bool {
    let now = Instant::now();
    if end > now {
        let _ = listener.timed_wait(|_| {}, end - now);
    }
    poll()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_parse() {
        assert_eq!(WaitMode::parse("event"), Some(WaitMode::Event));
        assert_eq!(WaitMode::parse("spin"), Some(WaitMode::Spin));
        assert_eq!(
            WaitMode::parse("predict:250"),
            Some(WaitMode::Predict {
                margin: Duration::from_micros(250)
            })
        );
        assert_eq!(WaitMode::parse("sometimes"), None);
    }

    #[test]
    fn the_period_follows_the_samples_and_ignores_bursts() {
        let mut w = Waiter::new(WaitMode::Event);
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut t = t0;
        w.arrived(t);
        for _ in 0..5 {
            t += ms(20);
            w.arrived(t);
        }
        assert_eq!(w.period, Some(ms(20)));
        // A burst: two at once, and one a millisecond after: neither is a spacing.
        w.arrived(t + Duration::from_micros(50));
        t += ms(1);
        w.arrived(t);
        assert_eq!(w.period, Some(ms(20)));
        // One late sample does not move the median; a new rate does, once it holds.
        t += ms(45);
        w.arrived(t);
        assert_eq!(w.period, Some(ms(20)));
        for _ in 0..12 {
            t += ms(10);
            w.arrived(t);
        }
        assert_eq!(w.period, Some(ms(10)));
    }
}
