//! Work meters: how a long stage tells a display how far it is (the verifier in triangles
//! through its check passes, the analysis in solver steps) without changing what it
//! computes.
//!
//! A [`Meter`] has a total fixed when it is made and a done counter that any worker thread
//! bumps with one relaxed atomic add ([`Meter::add`], or a [`Tally`] that adds in batches).
//! Only when the count crosses one of [`STEPS`] equal steps of the total (or the phase
//! changes) is the sink called — under the meter's own lock, so its calls are serialised
//! and their `done` never goes down — with `(done, total, note)`, `note` naming the phase.
//! The counter is read by nobody but the sink: no result depends on it, on the order in
//! which threads bump it, or on whether a sink is there at all.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Where a meter's reports go: `(done, total, note)`.
pub type Sink<'a> = &'a (dyn Fn(u64, u64, &str) + Sync);

/// Reports a meter sends at most over its total (phase changes aside): a display redraws
/// far less often than that, and a worker crosses a step boundary rarely enough that the
/// lock it then takes costs nothing measurable.
pub const STEPS: u64 = 1000;

/// Units a [`Tally`] gathers before it adds them to its meter.
const BATCH: u64 = 4096;

/// A known amount of work and how much of it is done.
pub struct Meter<'a> {
    total: u64,
    step: u64,
    done: AtomicU64,
    /// The last `done` reported and the current phase.
    shown: Mutex<(u64, String)>,
    sink: Option<Sink<'a>>,
}

impl<'a> Meter<'a> {
    /// A meter of `total` units (at least 1) reporting to `sink`.
    pub fn new(total: u64, sink: Option<Sink<'a>>) -> Meter<'a> {
        let total = total.max(1);
        Meter {
            total,
            step: (total / STEPS).max(1),
            done: AtomicU64::new(0),
            shown: Mutex::new((0, String::new())),
            sink,
        }
    }

    /// A meter that reports to nobody (it still counts).
    pub fn silent() -> Meter<'static> {
        Meter::new(1, None)
    }

    pub fn total(&self) -> u64 {
        self.total
    }

    /// Units done so far.
    pub fn done(&self) -> u64 {
        self.done.load(Ordering::Relaxed)
    }

    /// Count `n` more units done.
    pub fn add(&self, n: u64) {
        if n == 0 {
            return;
        }
        let before = self.done.fetch_add(n, Ordering::Relaxed);
        if self.sink.is_some() && before / self.step != (before + n) / self.step {
            self.report(None);
        }
    }

    /// A new phase begins, or its status changes: `note` is the note of every report
    /// until the next one; reported at once.
    pub fn phase(&self, note: &str) {
        self.report(Some(note));
    }

    /// Bring the count up to the total (work that turned out not to be needed, or the
    /// end) and report it.
    pub fn finish(&self) {
        self.done.fetch_max(self.total, Ordering::Relaxed);
        self.report(None);
    }

    /// A batching counter for one worker's loop.
    pub fn tally(&self) -> Tally<'_, 'a> {
        self.weighted(1).tally()
    }

    /// This meter in larger units: each one added counts `weight`.
    pub fn weighted(&self, weight: u64) -> Weighted<'_, 'a> {
        Weighted {
            meter: self,
            weight,
        }
    }

    fn report(&self, note: Option<&str>) {
        let Some(sink) = self.sink else { return };
        let mut shown = self.shown.lock().unwrap_or_else(|e| e.into_inner());
        let done = self.done().min(self.total);
        let fresh = note.is_some_and(|n| n != shown.1);
        if !fresh && done <= shown.0 {
            return;
        }
        if let Some(n) = note.filter(|_| fresh) {
            shown.1 = n.to_string();
        }
        shown.0 = shown.0.max(done);
        sink(shown.0, self.total, &shown.1);
    }
}

/// A meter seen in larger units (a pass whose units each stand for several of the
/// meter's).
#[derive(Clone, Copy)]
pub struct Weighted<'m, 'a> {
    meter: &'m Meter<'a>,
    weight: u64,
}

impl<'m, 'a> Weighted<'m, 'a> {
    pub fn add(&self, n: u64) {
        self.meter.add(n * self.weight);
    }

    /// A batching counter for one worker's loop.
    pub fn tally(&self) -> Tally<'m, 'a> {
        Tally {
            meter: self.meter,
            weight: self.weight,
            pending: 0,
        }
    }
}

/// Units counted locally and added to the meter every [`BATCH`] and when dropped, so a
/// tight loop touches the shared counter rarely.
pub struct Tally<'m, 'a> {
    meter: &'m Meter<'a>,
    weight: u64,
    pending: u64,
}

impl Tally<'_, '_> {
    pub fn add(&mut self, n: u64) {
        self.pending += n * self.weight;
        if self.pending >= BATCH {
            self.meter.add(std::mem::take(&mut self.pending));
        }
    }
}

impl Drop for Tally<'_, '_> {
    fn drop(&mut self) {
        self.meter.add(self.pending);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn reports_are_few_monotone_and_end_at_the_total() {
        let seen = Mutex::new(Vec::new());
        let sink = |d: u64, t: u64, n: &str| seen.lock().unwrap().push((d, t, n.to_string()));
        let m = Meter::new(1_000_000, Some(&sink));
        m.phase("a");
        (0..1000u64).into_par_iter().for_each(|_| {
            let mut t = m.tally();
            for _ in 0..500 {
                t.add(1);
            }
        });
        m.phase("b");
        m.finish();
        let seen = seen.into_inner().unwrap();
        assert!(seen.len() <= STEPS as usize + 3, "{} reports", seen.len());
        assert!(seen.len() > 10, "{} reports", seen.len());
        assert!(seen.windows(2).all(|w| w[0].0 <= w[1].0), "monotone");
        assert_eq!(seen.first().map(|s| (s.0, s.2.as_str())), Some((0, "a")));
        assert_eq!(
            seen.last().map(|s| (s.0, s.1)),
            Some((1_000_000, 1_000_000))
        );
        assert!(seen.iter().any(|s| s.0 == 500_000 && s.2 == "b"));
    }

    #[test]
    fn a_silent_meter_counts() {
        let m = Meter::silent();
        m.add(3);
        m.tally().add(2);
        assert_eq!(m.done(), 5);
    }
}
