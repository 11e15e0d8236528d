//! What the benches read about their own process from /proc (Linux): peak memory (VmHWM),
//! CPU time of the process and of its waited-for children, and the load average. The
//! machine is shared, so every bench reports CPU time beside wall time and the load it ran
//! under; each measured run is a fresh child process so that VmHWM is that run's own peak.
//!
//! Included by each bench with `mod common;` (a folder with `mod.rs`, so Cargo does not
//! take it for a bench target of its own). Each bench uses a subset, hence the allow.
#![allow(dead_code)]

/// Clock ticks per second of /proc/self/stat's time fields: Linux's USER_HZ, 100 on every
/// common build.
const TICKS_PER_SECOND: f64 = 100.0;

/// Peak resident set size (VmHWM) of this process so far, KiB; `None` without /proc.
pub fn vm_hwm_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// VmHWM in MiB (NaN without /proc).
pub fn vm_hwm_mb() -> f64 {
    vm_hwm_kb().map_or(f64::NAN, |kb| kb as f64 / 1024.0)
}

/// The sum of two time fields of /proc/self/stat, in seconds. `i` and `j` count from the
/// first field after the command name (which is in parentheses and may hold spaces), so
/// the line's field n is index n − 3.
fn stat_seconds(i: usize, j: usize) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(i)?.parse::<f64>().ok()? + f.get(j)?.parse::<f64>().ok()?;
    Some(ticks / TICKS_PER_SECOND)
}

/// CPU time of this process so far (all threads, user + system: utime and stime, fields
/// 14 and 15), seconds; NaN without /proc.
pub fn cpu_seconds() -> f64 {
    stat_seconds(11, 12).unwrap_or(f64::NAN)
}

/// CPU time (user + system: cutime and cstime, fields 16 and 17) of this process's
/// waited-for children, seconds; NaN without /proc.
pub fn children_cpu_seconds() -> f64 {
    stat_seconds(13, 14).unwrap_or(f64::NAN)
}

/// The 1-minute load average (other jobs on the machine inflate wall times); "?" without
/// /proc.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

/// The whole /proc/loadavg line (1, 5 and 15-minute averages, running/total tasks, last
/// pid), trimmed; empty without /proc.
pub fn load_average_line() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .trim()
        .to_string()
}
