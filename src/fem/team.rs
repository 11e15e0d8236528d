//! A small team of threads for the solver's inner loops: the caller and `n − 1` helpers
//! that live for one solver call ([`with_team`]), so that handing out one of a CG
//! iteration's ~40 short steps (element and stencil products, transfers, vector passes,
//! 5–100 µs each at top3d's 60×20×4) costs a cache-line round trip rather than a thread
//! wake-up, as rayon's fork-join would between steps.
//!
//! Invariants:
//! * **Results never depend on the team.** Work is cut into the same chunks whatever the
//!   team size; the team only decides which member computes which part, and every sum is
//!   over fixed chunks combined in chunk order. The solo fallback below runs the same
//!   parts on the caller, so it changes no bit either.
//! * **Sound by construction.** A [`Team`] is neither `Send` nor `Sync`, and a job is
//!   `Fn + Sync`, so a job cannot capture the team and call [`Team::run`] from a helper
//!   (or re-entrantly from the caller) while the helpers read the current job; the
//!   compiler refuses it:
//!
//!   ```compile_fail
//!   fglc::fem::team::with_team(2, &Default::default(), |team| {
//!       team.run(2, &|_| team.run(2, &|_| {}));
//!   });
//!   ```
//!   (without the inner call it compiles:)
//!   ```
//!   fglc::fem::team::with_team(2, &Default::default(), |team| {
//!       team.run(2, &|_| {});
//!   });
//!   ```
//! * **No member waits for a part nobody started.** Each part of a job is claimed once
//!   (an atomic per part): a helper takes its own part, then any other still free; the
//!   caller, after part 0 (always its own), takes every part still free. A helper that
//!   is asleep or descheduled therefore delays nothing but the parts it has begun.
//! * **Waiting members do not hold a core.** A member that waits (a helper for the next
//!   job, the caller for the helpers' parts) spins for [`SPIN_BEFORE_PARK`] and then
//!   parks (`std::thread::park`, a futex); whoever makes the awaited condition true
//!   unparks it. On a machine whose cores are busy with other work the spinning would
//!   otherwise take the time slices the team's own members need.
//! * **The team measures whether it pays** ([`Pace`]). For each parallel job the caller
//!   compares the wall time with what the caller alone would have taken (its own part's
//!   time × parts). When the helpers cost more than they save — other processes hold the
//!   cores — the team runs solo for a while (doubling up to [`SOLO_MAX`]) and then tries
//!   again. The state lives in a [`Pace`] that outlives a team (a `Solver` keeps one), so
//!   the next solver call starts from what the last one learnt.
//! * Never more members than the cores the machine can give ([`team_size`]): the cores
//!   less the other runnable tasks at the solver call. Spinning members that outnumber
//!   the free cores wait for each other's time slices, and a helper kept off a core by
//!   other work holds up the job it claimed.

use std::cell::{Cell, UnsafeCell};
use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::SeqCst};
use std::sync::{Mutex, OnceLock};
use std::thread::Thread;
use std::time::{Duration, Instant};

/// How long a waiting member spins before it parks: longer than the sequential gaps
/// between a V-cycle's steps, short next to a time slice.
pub const SPIN_BEFORE_PARK: Duration = Duration::from_micros(50);

/// Below this many entries a step runs on the caller alone (handing it out costs more
/// than it saves).
pub const MIN_PARALLEL_LEN: usize = 2048;

/// Most members of a team (the part count is packed into the job ticket's low bits).
pub const MAX_TEAM: usize = 64;
const PARTS_BITS: u32 = 8;
const PARTS_MASK: usize = (1 << PARTS_BITS) - 1;

/// The first solo period after the helpers did not pay, and the longest one (each
/// failed retry doubles it). A retry costs at most [`LOSS_LIMIT`] plus one job.
pub const SOLO_FIRST: Duration = Duration::from_millis(10);
pub const SOLO_MAX: Duration = Duration::from_millis(640);
/// Parallel jobs per verdict: the helpers must have saved time over this many jobs.
const WINDOW: u32 = 64;
/// A loss this large ends the window early.
const LOSS_LIMIT: Duration = Duration::from_millis(1);

/// The team size for a thread budget: never more than the cores the machine can give
/// now ([`free_cores`]: spinning members beyond them wait for each other's time slices,
/// and a helper that other work keeps off a core holds up every job it has claimed;
/// bench/RESULTS.md) nor [`MAX_TEAM`]. Asked at every solver call, so a team follows the
/// machine's load. The size changes no result.
pub fn team_size(threads: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    threads.min(free_cores(cores)).clamp(1, MAX_TEAM)
}

/// Cores not taken by other work at this moment: `cores` less the runnable tasks of other
/// processes — the kernel's count of runnable tasks (the fourth field of `/proc/loadavg`)
/// less this process's own runnable threads (state `R` in `/proc/self/task/*/stat`: the
/// caller, and pool workers still spinning after their last job, are not other work). At
/// least 1; all `cores` where the counts cannot be read. Like `available_parallelism`
/// (which reads the CPU set), this asks the machine, not an input.
fn free_cores(cores: usize) -> usize {
    let total = std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| {
        s.split_whitespace()
            .nth(3)
            .and_then(|f| f.split('/').next())
            .and_then(|n| n.parse::<usize>().ok())
    });
    let own = std::fs::read_dir("/proc/self/task").ok().map(|tasks| {
        tasks
            .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("stat")).ok())
            .filter(|stat| {
                // The state follows the command name, which is in parentheses.
                stat.rfind(')')
                    .and_then(|i| stat[i + 1..].split_whitespace().next())
                    .is_some_and(|state| state == "R")
            })
            .count()
    });
    match (total, own) {
        (Some(t), Some(o)) => cores.saturating_sub(t.saturating_sub(o.max(1))).max(1),
        _ => cores,
    }
}

/// What the caller has learnt about whether its helpers pay; kept between teams.
#[derive(Debug, Default)]
pub struct Pace {
    state: Mutex<PaceState>,
}

#[derive(Clone, Copy, Debug, Default)]
struct PaceState {
    /// Run solo until then.
    solo_until: Option<Instant>,
    /// The next solo period (0: [`SOLO_FIRST`]).
    backoff: Duration,
    /// Time the helpers saved (negative: cost) over the current window, ns.
    credit_ns: i64,
    /// Parallel jobs in the current window.
    runs: u32,
}

impl PaceState {
    fn solo(&self, now: Instant) -> bool {
        self.solo_until.is_some_and(|t| now < t)
    }

    /// Book one parallel job: `parts` parts, the caller's own part took `own`, the whole
    /// job `total`.
    fn record(&mut self, now: Instant, parts: usize, own: Duration, total: Duration) {
        let alone = own.as_nanos() as i64 * parts as i64;
        self.credit_ns += alone - total.as_nanos() as i64;
        self.runs += 1;
        let lost = self.credit_ns < -(LOSS_LIMIT.as_nanos() as i64);
        if lost || (self.runs >= WINDOW && self.credit_ns < 0) {
            let wait = self.backoff.max(SOLO_FIRST);
            self.solo_until = Some(now + wait);
            self.backoff = (wait * 2).min(SOLO_MAX);
            self.credit_ns = 0;
            self.runs = 0;
        } else if self.runs >= WINDOW {
            self.backoff = SOLO_FIRST;
            self.credit_ns = 0;
            self.runs = 0;
        }
    }
}

type Job = *const (dyn Fn(usize) + Sync);

/// A waiting member's flag and handle, for whoever wakes it.
struct Sleeper {
    sleeping: AtomicBool,
    thread: OnceLock<Thread>,
}

impl Sleeper {
    fn new() -> Sleeper {
        Sleeper {
            sleeping: AtomicBool::new(false),
            thread: OnceLock::new(),
        }
    }

    /// Unpark the member if it is parked (or about to park). Call after making the
    /// condition it waits for true (with `SeqCst`).
    fn wake(&self) {
        if self.sleeping.load(SeqCst) && self.sleeping.swap(false, SeqCst) {
            if let Some(t) = self.thread.get() {
                t.unpark();
            }
        }
    }
}

struct Shared {
    /// The current job's ticket: a job counter in the high bits, its part count in the
    /// low [`PARTS_BITS`]; 0 before the first job.
    ticket: AtomicUsize,
    /// The current job; written by the caller only while no helper may read it (see
    /// [`Team::run`]).
    job: UnsafeCell<Option<Job>>,
    /// Per part, the ticket of the last job whose part was claimed (claims raise it).
    claims: Vec<AtomicUsize>,
    /// Parts finished by helpers in the current job.
    done: AtomicUsize,
    quit: AtomicBool,
    panicked: AtomicBool,
    caller: Sleeper,
    helpers: Vec<Sleeper>,
}

// SAFETY: `job` is written only by the caller in `Team::run`, before the ticket that
// publishes it and after every part of the previous job has finished; a helper reads it
// only after claiming a part of the ticket's job, which the caller then waits for (see
// `Team::run`). Everything else is atomic or written once before the helpers start.
#[allow(unsafe_code)]
unsafe impl Sync for Shared {}

impl Shared {
    /// Claim part `p` of the job with ticket `t` (fails if taken, or if `t` is stale).
    fn claim(&self, p: usize, t: usize) -> bool {
        self.claims[p].fetch_max(t, SeqCst) < t
    }
}

/// The team of one solver call. Not `Send`, not `Sync` (see the module doc).
pub struct Team<'a> {
    shared: Option<&'a Shared>,
    size: usize,
    pace: Cell<PaceState>,
    /// Tickets issued so far.
    jobs: Cell<usize>,
    _not_send_sync: PhantomData<*const ()>,
}

/// Run `body` with a team of [`team_size`]`(threads)` members (the caller and helpers);
/// `pace` carries what earlier teams learnt.
pub fn with_team<R>(threads: usize, pace: &Pace, body: impl FnOnce(&Team) -> R) -> R {
    with_members(team_size(threads), pace, body)
}

/// Run `body` with a team of exactly `size` members (at most [`MAX_TEAM`]; fewer if the OS
/// refuses a thread), whatever the machine's cores (the tests use it to exercise real
/// helpers on any machine).
fn with_members<R>(size: usize, pace: &Pace, body: impl FnOnce(&Team) -> R) -> R {
    let size = size.clamp(1, MAX_TEAM);
    let start = *pace.state.lock().unwrap_or_else(|e| e.into_inner());
    if size <= 1 {
        return body(&Team::solo());
    }
    let shared = Shared {
        ticket: AtomicUsize::new(0),
        job: UnsafeCell::new(None),
        claims: (0..size).map(|_| AtomicUsize::new(0)).collect(),
        done: AtomicUsize::new(0),
        quit: AtomicBool::new(false),
        panicked: AtomicBool::new(false),
        caller: Sleeper::new(),
        helpers: (1..size).map(|_| Sleeper::new()).collect(),
    };
    let _ = shared.caller.thread.set(std::thread::current());
    std::thread::scope(|s| {
        // Whatever happens in `body`, tell the helpers to leave (else the scope would
        // wait for them forever).
        struct Quit<'s>(&'s Shared);
        impl Drop for Quit<'_> {
            fn drop(&mut self) {
                self.0.quit.store(true, SeqCst);
                self.0.helpers.iter().for_each(Sleeper::wake);
            }
        }
        let _quit = Quit(&shared);
        let mut members = 1;
        for member in 1..size {
            let st = &shared;
            let spawned = std::thread::Builder::new()
                .name(format!("fglc-team-{member}"))
                .spawn_scoped(s, move || helper(st, member));
            if spawned.is_err() {
                break; // a smaller team (the OS refused a thread): same results
            }
            members += 1;
        }
        let team = Team {
            shared: (members > 1).then_some(&shared),
            size: members,
            pace: Cell::new(start),
            jobs: Cell::new(0),
            _not_send_sync: PhantomData,
        };
        let out = body(&team);
        *pace.state.lock().unwrap_or_else(|e| e.into_inner()) = team.pace.get();
        out
    })
}

/// Wait until `ready()`: spin for [`SPIN_BEFORE_PARK`] (the clock is read every 64 spins:
/// a spin-loop hint costs from a few to ~140 cycles depending on the CPU), then park,
/// announcing it in `me.sleeping` for the waker ([`Sleeper::wake`]). `ready` must read
/// with `SeqCst`: then either it sees the waker's write or the waker sees the flag.
fn wait_until(me: &Sleeper, ready: impl Fn() -> bool) {
    let mut spins = 0u32;
    let mut start = None;
    while !ready() {
        spins = spins.wrapping_add(1);
        if !spins.is_multiple_of(64) {
            std::hint::spin_loop();
            continue;
        }
        let t0 = *start.get_or_insert_with(Instant::now);
        if t0.elapsed() < SPIN_BEFORE_PARK {
            std::hint::spin_loop();
            continue;
        }
        me.sleeping.store(true, SeqCst);
        if ready() {
            me.sleeping.store(false, SeqCst);
            return;
        }
        // Returns at once if woken since the flag was set; spurious returns loop.
        std::thread::park();
    }
}

fn helper(st: &Shared, member: usize) {
    let me = &st.helpers[member - 1];
    let _ = me.thread.set(std::thread::current());
    let mut seen = 0;
    loop {
        wait_until(me, || {
            st.ticket.load(SeqCst) != seen || st.quit.load(SeqCst)
        });
        let t = st.ticket.load(SeqCst);
        if t == seen {
            return; // quit, and no job since the last one
        }
        seen = t;
        let parts = t & PARTS_MASK;
        if member >= parts {
            continue;
        }
        // Own part first, then any other helper part still free.
        for p in (member..parts).chain(1..member) {
            if !st.claim(p, t) {
                continue;
            }
            // SAFETY: the claim succeeded for ticket `t`, so `t` is the current job (a
            // later job's claims would have raised the part's ticket above `t`) and the
            // caller does not return from it, nor write `job`, before this part's `done`
            // increment below; it wrote `job` before publishing `t` (SeqCst, read above).
            #[allow(unsafe_code)]
            let job = unsafe { *st.job.get() };
            if let Some(job) = job {
                // SAFETY: the closure outlives the job (same argument).
                #[allow(unsafe_code)]
                let f = unsafe { &*job };
                if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(p))).is_err() {
                    st.panicked.store(true, SeqCst);
                }
            }
            st.done.fetch_add(1, SeqCst);
            st.caller.wake();
        }
    }
}

impl<'a> Team<'a> {
    /// The one-member team (no helpers).
    pub fn solo() -> Team<'static> {
        Team {
            shared: None,
            size: 1,
            pace: Cell::new(PaceState::default()),
            jobs: Cell::new(0),
            _not_send_sync: PhantomData,
        }
    }

    /// Members of the team (1 for the solo team).
    pub fn size(&self) -> usize {
        self.size
    }

    /// Run `f(part)` for every `part in 0..parts.min(size)`, spread over the team (part 0
    /// on the caller); returns when all are done. Which member runs which part changes
    /// nothing but the time.
    pub fn run(&self, parts: usize, f: &(dyn Fn(usize) + Sync)) {
        let parts = parts.min(self.size);
        let now = Instant::now();
        let solo = parts <= 1 || self.pace.get().solo(now);
        let Some(st) = self.shared.filter(|_| !solo) else {
            for p in 0..parts {
                f(p);
            }
            return;
        };
        let jobs = self.jobs.get() + 1;
        self.jobs.set(jobs);
        let t = (jobs << PARTS_BITS) | parts;
        // SAFETY: lifetime erasure of `f`: this function does not return before every
        // claimed part has finished (the `done` wait below), so `f` outlives every use.
        // No helper reads `job` now: the previous job's parts have all finished, and a
        // helper reads it only after claiming a part of the job it belongs to.
        #[allow(unsafe_code)]
        unsafe {
            *st.job.get() = Some(std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f));
        }
        st.done.store(0, SeqCst);
        st.ticket.store(t, SeqCst);
        st.helpers[..parts - 1].iter().for_each(Sleeper::wake);
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(0)));
        let own = now.elapsed();
        // Every part no helper has claimed yet, from the last (helpers start at their
        // own). All are claimed before returning, so no helper can start one later; after
        // a panic they are claimed but not run.
        let mut helped = 0;
        let mut rest = Ok(());
        for p in (1..parts).rev() {
            if !st.claim(p, t) {
                helped += 1;
            } else if mine.is_ok() && rest.is_ok() {
                rest = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(p)));
            }
        }
        wait_until(&st.caller, || st.done.load(SeqCst) == helped);
        let end = Instant::now();
        let mut pace = self.pace.get();
        pace.record(end, parts, own, end - now);
        self.pace.set(pace);
        if let Err(e) = mine.and(rest) {
            std::panic::resume_unwind(e);
        }
        if st.panicked.load(SeqCst) {
            panic!("a solver thread panicked");
        }
    }

    /// Cut `M` equally long vectors into chunks of `chunk` entries (the last may be
    /// shorter), call `f(chunk_index, chunks)` for each, spread over the team, and return
    /// the results in chunk order.
    pub fn chunks<T: Send, R: Send, const M: usize>(
        &self,
        muts: [&mut [T]; M],
        chunk: usize,
        f: impl Fn(usize, [&mut [T]; M]) -> R + Sync,
    ) -> Vec<R> {
        let len = muts.first().map_or(0, |v| v.len());
        assert!(
            muts.iter().all(|v| v.len() == len),
            "vectors of different lengths"
        );
        assert!(chunk > 0);
        let count = len.div_ceil(chunk);
        let parts = if len < MIN_PARALLEL_LEN {
            1
        } else {
            self.size.min(count)
        };
        let ptrs = muts.map(|v| SharedMut::new(v));
        self.collect(count, parts, |c| {
            let lo = c * chunk;
            let hi = (lo + chunk).min(len);
            // SAFETY: chunk ranges of different `c` are disjoint, and `collect` calls each
            // `c` exactly once.
            #[allow(unsafe_code)]
            let slices = ptrs.each_ref().map(|v| unsafe { v.range(lo, hi) });
            f(c, slices)
        })
    }

    /// `Σ a_i b_i` over fixed chunks of [`crate::fem::par::CHUNK`], added in chunk order.
    pub fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len());
        self.chunk_sums(a.len(), |lo, hi| {
            a[lo..hi]
                .iter()
                .zip(&b[lo..hi])
                .map(|(p, q)| p * q)
                .sum::<f64>()
        })
    }

    /// Euclidean norm of an f32 vector, accumulated in f64 over the same fixed chunks.
    pub fn norm32(&self, a: &[f32]) -> f64 {
        self.chunk_sums(a.len(), |lo, hi| {
            a[lo..hi].iter().map(|&v| v as f64 * v as f64).sum::<f64>()
        })
        .sqrt()
    }

    /// `Σ_c sum(lo_c, hi_c)` over the fixed chunks `[lo_c, hi_c)` of `0..len`, added in
    /// chunk order.
    fn chunk_sums(&self, len: usize, sum: impl Fn(usize, usize) -> f64 + Sync) -> f64 {
        let chunk = super::par::CHUNK;
        let parts: Vec<f64> = self.map(len.div_ceil(chunk), |c| {
            sum(c * chunk, ((c + 1) * chunk).min(len))
        });
        parts.into_iter().sum()
    }

    /// `f(i)` for `i in 0..count`, spread over the team, results in order.
    pub fn map<R: Send>(&self, count: usize, f: impl Fn(usize) -> R + Sync) -> Vec<R> {
        self.collect(count, self.size.min(count).max(1), f)
    }

    /// `f(i)` for `i in 0..count`, item `i` on part `share(count, p, parts)`, results in
    /// order.
    fn collect<R: Send>(
        &self,
        count: usize,
        parts: usize,
        f: impl Fn(usize) -> R + Sync,
    ) -> Vec<R> {
        let mut out: Vec<std::mem::MaybeUninit<R>> = Vec::with_capacity(count);
        out.resize_with(count, std::mem::MaybeUninit::uninit);
        let results = SharedMut::new(&mut out[..]);
        self.run(parts, &|p| {
            for i in share(count, p, parts) {
                let r = f(i);
                // SAFETY: entry `i` belongs to exactly one part's share.
                #[allow(unsafe_code)]
                unsafe {
                    results.range(i, i + 1)[0].write(r);
                }
            }
        });
        // SAFETY: every entry `0..count` was written exactly once above (each index lies
        // in exactly one part's share, every part ran; a panic would have propagated).
        #[allow(unsafe_code)]
        out.into_iter()
            .map(|v| unsafe { v.assume_init() })
            .collect()
    }
}

/// Part `p` of `parts` of the items `0..count`: contiguous, sizes differing by at most one.
pub fn share(count: usize, p: usize, parts: usize) -> Range<usize> {
    (count * p / parts)..(count * (p + 1) / parts)
}

/// A mutable slice handed to several team members, each of which takes disjoint ranges.
struct SharedMut<'a, T> {
    ptr: *mut T,
    len: usize,
    _slice: PhantomData<&'a mut [T]>,
}

// SAFETY: a `SharedMut` only hands out `&mut` to ranges its users promise are disjoint
// (`range` is unsafe); with that, sending it to other threads is like sending disjoint
// `&mut [T]` sub-slices, which requires `T: Send`.
#[allow(unsafe_code)]
unsafe impl<T: Send> Sync for SharedMut<'_, T> {}
#[allow(unsafe_code)]
unsafe impl<T: Send> Send for SharedMut<'_, T> {}

impl<'a, T> SharedMut<'a, T> {
    fn new(s: &'a mut [T]) -> Self {
        SharedMut {
            ptr: s.as_mut_ptr(),
            len: s.len(),
            _slice: PhantomData,
        }
    }

    /// # Safety
    /// No two live results of `range` may overlap.
    #[allow(unsafe_code)]
    #[allow(clippy::mut_from_ref)]
    unsafe fn range(&self, lo: usize, hi: usize) -> &'a mut [T] {
        assert!(
            lo <= hi && hi <= self.len,
            "range {lo}..{hi} of {}",
            self.len
        );
        // SAFETY: in bounds (asserted); exclusivity is the caller's promise.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(lo), hi - lo) }
    }
}

#[cfg(test)]
mod tests;
