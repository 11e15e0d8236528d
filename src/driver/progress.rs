//! Progress bars (indicatif) for the pipeline's observer, drawn on stderr only when it is
//! a terminal and `--quiet` is not given; without a terminal every call is a no-op and
//! nothing here changes a result.
//!
//! One bar at a time, for the stage that reported last. A stage with a known amount of
//! work (optimizer iterations, cells, the verifier's triangles through its passes, the
//! analysis' solver steps, bytes of a file) gets a bar with done / total, rate and ETA,
//! its note naming the current pass or step; a stage without one (`total = 0`: the
//! lattice's welding and trim, reading a mesh, building the skeleton) gets a spinner with
//! the elapsed time. Both are also redrawn by indicatif's own thread, so the elapsed time
//! and the ETA move while a step computes; a bar's last state is drawn once when its
//! stage ends. Counts and rates past 10 000 have three significant figures and a prefix. Colour follows
//! [`super::color`] (`NO_COLOR`, `CLICOLOR_FORCE`).

use crate::pipeline::{Observer, Stage};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Duration;

/// How often a bar redraws on its own.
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
            (Kind::Count, true) => "{prefix:>9.bold.cyan} [{bar:32.cyan/blue}] {done}/{total} {rate} ETA {eta} {msg} ({elapsed})",
            (Kind::Count, false) => "{prefix:>9} [{bar:32}] {done}/{total} {rate} ETA {eta} {msg} ({elapsed})",
            (Kind::Bytes, true) => "{prefix:>9.bold.cyan} [{bar:32.cyan/blue}] {binary_bytes}/{binary_total_bytes} {binary_bytes_per_sec} ETA {eta} {msg}",
            (Kind::Bytes, false) => "{prefix:>9} [{bar:32}] {binary_bytes}/{binary_total_bytes} {binary_bytes_per_sec} ETA {eta} {msg}",
            (Kind::Spinner, true) => "{prefix:>9.bold.cyan} {spinner:.cyan} {msg} ({elapsed})",
            (Kind::Spinner, false) => "{prefix:>9} {spinner} {msg} ({elapsed})",
        }
    }

    fn bar(&self, stage: Stage, kind: Kind, total: u64, note: &str) -> ProgressBar {
        let target = ProgressDrawTarget::stderr();
        let bar = match kind {
            Kind::Spinner => ProgressBar::with_draw_target(None, target),
            _ => ProgressBar::with_draw_target(Some(total), target),
        };
        if let Ok(style) = ProgressStyle::with_template(Bars::template(kind, self.color)) {
            let style = style
                .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = w.write_str(&rate(s.per_sec()));
                })
                .with_key("done", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = w.write_str(&count(s.pos()));
                })
                .with_key("total", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = w.write_str(&count(s.len().unwrap_or(0)));
                });
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(stage.name());
        bar.set_message(note.to_string());
        // Redrawn on its own too, so the elapsed time and the ETA move during a long step.
        bar.enable_steady_tick(TICK);
        bar
    }
}

/// A rate with three significant figures (four below 10 000): `0.52/s`, `61.4/s`,
/// `5972/s`, `23.5k/s`, `2.35M/s`.
fn rate(per_sec: f64) -> String {
    if !per_sec.is_finite() || per_sec <= 0.0 {
        "0/s".to_string()
    } else if per_sec >= 9999.5 {
        format!("{}/s", si(per_sec))
    } else if per_sec >= 100.0 {
        format!("{per_sec:.0}/s")
    } else if per_sec >= 10.0 {
        format!("{per_sec:.1}/s")
    } else {
        format!("{per_sec:.2}/s")
    }
}

/// A count as is below 10 000, else with three significant figures and a unit prefix:
/// `940`, `9999`, `10.0k`, `940k`, `12.2M`.
fn count(n: u64) -> String {
    if n < 10_000 {
        n.to_string()
    } else {
        si(n as f64)
    }
}

/// `x` (at least 1) with three significant figures and k, M, G or T.
fn si(mut x: f64) -> String {
    let mut unit = 0;
    while x >= 999.5 && unit < 4 {
        x /= 1000.0;
        unit += 1;
    }
    let prefix = ["", "k", "M", "G", "T"][unit];
    if x < 9.995 {
        format!("{x:.2}{prefix}")
    } else if x < 99.95 {
        format!("{x:.1}{prefix}")
    } else {
        format!("{x:.0}{prefix}")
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
            *current = Some((stage, kind, self.bar(stage, kind, total, note)));
        }
        if let Some((_, kind, bar)) = current.as_ref() {
            // The note first: a fresh bar's first frame names its pass.
            if !note.is_empty() {
                bar.set_message(note.to_string());
            }
            if *kind != Kind::Spinner {
                if bar.length() != Some(total.max(done)) {
                    bar.set_length(total.max(done));
                }
                bar.set_position(done);
            }
        }
    }

    fn finished(&self, stage: Stage) {
        let mut current = self.current.lock().unwrap_or_else(|e| e.into_inner());
        if current.as_ref().is_some_and(|(s, _, _)| *s == stage) {
            if let Some((_, kind, bar)) = current.take() {
                // The last state once (a bar's final count), however soon after the
                // previous frame the stage ended; then the line is cleared.
                if kind != Kind::Spinner {
                    bar.force_draw();
                }
                bar.finish_and_clear();
            }
        }
    }
}

impl Drop for Bars {
    /// A command that stops early (an error) leaves no bar on the screen above its
    /// diagnostics.
    fn drop(&mut self) {
        let current = self.current.get_mut().unwrap_or_else(|e| e.into_inner());
        if let Some((_, _, bar)) = current.take() {
            bar.finish_and_clear();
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
    use super::{count, rate};

    #[test]
    fn rates_have_few_digits() {
        assert_eq!(rate(5971.5345), "5972/s");
        assert_eq!(rate(61.3728), "61.4/s");
        assert_eq!(rate(0.5234), "0.52/s");
        assert_eq!(rate(0.0), "0/s");
        assert_eq!(rate(f64::NAN), "0/s");
        assert_eq!(rate(23_456.0), "23.5k/s");
        assert_eq!(rate(2_345_678.0), "2.35M/s");
        assert_eq!(rate(999_700.0), "1.00M/s");
    }

    #[test]
    fn counts_have_few_digits_past_ten_thousand() {
        assert_eq!(count(940), "940");
        assert_eq!(count(9999), "9999");
        assert_eq!(count(10_000), "10.0k");
        assert_eq!(count(940_064), "940k");
        assert_eq!(count(12_220_832), "12.2M");
        assert_eq!(count(99_960), "100k");
    }
}
