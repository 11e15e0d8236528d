//! Progress bars (indicatif) for the pipeline's observer, drawn on stderr only when it is
//! a terminal and `--quiet` is not given; without a terminal every call is a no-op and
//! nothing here changes a result.
//!
//! One bar at a time, for the stage that reported last. A stage with a known amount of
//! work (optimizer iterations, cells, bytes of a file) gets a bar with done / total, rate
//! and ETA; a stage without one (`total = 0`: the lattice's welding and trim, the verifier
//! and the analysis until they report steps) gets a spinner with the elapsed time, ticked
//! by indicatif's own thread so that it moves while the stage computes. Colour follows
//! [`super::color`] (`NO_COLOR`, `CLICOLOR_FORCE`).

use crate::pipeline::{Observer, Stage};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Duration;

/// How often a spinner redraws on its own.
const TICK: Duration = Duration::from_millis(120);

/// The kind of bar a stage's report asks for.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Count,
    Bytes,
    Spinner,
}

/// The bars of one command's run.
pub struct Bars {
    enabled: bool,
    color: bool,
    current: Mutex<Option<(Stage, Kind, ProgressBar)>>,
}

impl Bars {
    /// Bars on stderr when it is a terminal and not `quiet`.
    pub fn new(quiet: bool) -> Self {
        Bars {
            enabled: !quiet && std::io::stderr().is_terminal(),
            color: super::color::stderr(),
            current: Mutex::new(None),
        }
    }

    fn template(kind: Kind, color: bool) -> &'static str {
        match (kind, color) {
            (Kind::Count, true) => "{prefix:>9.bold.cyan} [{bar:32.cyan/blue}] {pos}/{len} {rate} ETA {eta} {msg} ({elapsed})",
            (Kind::Count, false) => "{prefix:>9} [{bar:32}] {pos}/{len} {rate} ETA {eta} {msg} ({elapsed})",
            (Kind::Bytes, true) => "{prefix:>9.bold.cyan} [{bar:32.cyan/blue}] {binary_bytes}/{binary_total_bytes} {binary_bytes_per_sec} ETA {eta} {msg}",
            (Kind::Bytes, false) => "{prefix:>9} [{bar:32}] {binary_bytes}/{binary_total_bytes} {binary_bytes_per_sec} ETA {eta} {msg}",
            (Kind::Spinner, true) => "{prefix:>9.bold.cyan} {spinner:.cyan} {msg} ({elapsed})",
            (Kind::Spinner, false) => "{prefix:>9} {spinner} {msg} ({elapsed})",
        }
    }

    fn bar(&self, stage: Stage, kind: Kind, total: u64) -> ProgressBar {
        let target = ProgressDrawTarget::stderr();
        let bar = match kind {
            Kind::Spinner => ProgressBar::with_draw_target(None, target),
            _ => ProgressBar::with_draw_target(Some(total), target),
        };
        if let Ok(style) = ProgressStyle::with_template(Bars::template(kind, self.color)) {
            let style = style.with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&rate(s.per_sec()));
            });
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(stage.name());
        if kind == Kind::Spinner {
            bar.enable_steady_tick(TICK);
        }
        bar
    }
}

/// A rate with three significant figures at most: `0.52/s`, `61.4/s`, `5972/s`.
fn rate(per_sec: f64) -> String {
    if !per_sec.is_finite() || per_sec <= 0.0 {
        "0/s".to_string()
    } else if per_sec >= 100.0 {
        format!("{per_sec:.0}/s")
    } else if per_sec >= 10.0 {
        format!("{per_sec:.1}/s")
    } else {
        format!("{per_sec:.2}/s")
    }
}

fn kind_of(stage: Stage, total: u64) -> Kind {
    match (stage, total) {
        (_, 0) => Kind::Spinner,
        (Stage::Emit, _) => Kind::Bytes,
        _ => Kind::Count,
    }
}

impl Observer for Bars {
    fn progress(&self, stage: Stage, done: u64, total: u64, note: &str) {
        if !self.enabled {
            return;
        }
        let kind = kind_of(stage, total);
        let mut current = self.current.lock().unwrap_or_else(|e| e.into_inner());
        let fresh = current
            .as_ref()
            .is_none_or(|(s, k, _)| *s != stage || *k != kind);
        if fresh {
            if let Some((_, _, old)) = current.take() {
                old.finish_and_clear();
            }
            *current = Some((stage, kind, self.bar(stage, kind, total)));
        }
        if let Some((_, kind, bar)) = current.as_ref() {
            if *kind != Kind::Spinner {
                if bar.length() != Some(total.max(done)) {
                    bar.set_length(total.max(done));
                }
                bar.set_position(done);
            }
            if !note.is_empty() {
                bar.set_message(note.to_string());
            }
        }
    }

    fn finished(&self, stage: Stage) {
        let mut current = self.current.lock().unwrap_or_else(|e| e.into_inner());
        if current.as_ref().is_some_and(|(s, _, _)| *s == stage) {
            if let Some((_, _, bar)) = current.take() {
                bar.finish_and_clear();
            }
        }
    }
}

/// A writer that reports the bytes through it to an observer as `Stage::Emit` progress,
/// against `total` (the file's expected size; the bar grows if the file is larger). Reports
/// are throttled to one per `STEP` bytes.
pub struct Counting<'a> {
    inner: &'a mut dyn std::io::Write,
    observer: &'a dyn Observer,
    total: u64,
    done: u64,
    reported: u64,
    note: &'a str,
}

/// Bytes between two progress reports of a [`Counting`] writer.
const STEP: u64 = 1 << 20;

impl<'a> Counting<'a> {
    pub fn new(
        inner: &'a mut dyn std::io::Write,
        observer: &'a dyn Observer,
        total: u64,
        note: &'a str,
    ) -> Self {
        observer.progress(Stage::Emit, 0, total.max(1), note);
        Counting {
            inner,
            observer,
            total: total.max(1),
            done: 0,
            reported: 0,
            note,
        }
    }
}

impl std::io::Write for Counting<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.done += n as u64;
        if self.done - self.reported >= STEP {
            self.reported = self.done;
            self.observer
                .progress(Stage::Emit, self.done, self.total, self.note);
        }
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Drop for Counting<'_> {
    fn drop(&mut self) {
        self.observer
            .progress(Stage::Emit, self.done, self.total, self.note);
    }
}

#[cfg(test)]
mod tests {
    use super::rate;

    #[test]
    fn rates_have_few_digits() {
        assert_eq!(rate(5971.5345), "5972/s");
        assert_eq!(rate(61.3728), "61.4/s");
        assert_eq!(rate(0.5234), "0.52/s");
        assert_eq!(rate(0.0), "0/s");
        assert_eq!(rate(f64::NAN), "0/s");
    }
}
