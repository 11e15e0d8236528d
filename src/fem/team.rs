//! A small team of threads for the solver's inner loops: the caller and `n − 1` helpers
//! that spin between jobs, so handing out a job costs a cache-line round trip rather than
//! a wake-up.
//!
//! Why not rayon here: one CG iteration of the multigrid solver is about forty short
//! parallel steps (element products, stencil products, transfers, vector passes), each
//! 5–100 µs at top3d's 60×20×4. With rayon's fork-join, the idle worker has often gone to
//! sleep between steps and every step pays a wake-up (measured: 4,300 context switches a
//! second and ≈ 20 % of the run in the kernel's scheduler, so two threads were only 1.05×
//! faster than one). A team lives for one call of the solver ([`with_team`]); its helpers
//! spin (then yield) while the caller runs the sequential parts, which is the point: they
//! are ready for the next step.
//!
//! Work is always cut into the same chunks whatever the team size; the team only decides
//! which member computes which chunk. Every sum is over fixed chunks combined in chunk
//! order, so results are bit-identical for any number of threads.

use std::cell::UnsafeCell;
use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// How long a waiting member spins before it starts yielding its core: longer than the
/// sequential gaps between a V-cycle's steps, shorter than anything a user would notice
/// as a busy core.
const SPIN_BEFORE_YIELD: std::time::Duration = std::time::Duration::from_micros(50);

/// Below this many entries a step runs on the caller alone (handing it out costs more
/// than it saves).
pub const MIN_PARALLEL_LEN: usize = 2048;

type Job = *const (dyn Fn(usize) + Sync);

struct State {
    /// Incremented by the caller to publish a job.
    epoch: AtomicUsize,
    /// Helpers done with the current job.
    done: AtomicUsize,
    job: UnsafeCell<(Option<Job>, usize)>,
    quit: AtomicBool,
    panicked: AtomicBool,
}

// SAFETY: `job` is written only by the caller while no helper reads it (between a job's
// completion, observed through `done`, and the next `epoch` increment, which publishes it
// with release ordering); helpers read it only after observing that increment.
#[allow(unsafe_code)]
unsafe impl Sync for State {}

/// The team of one solver call. `Team::solo()` is the one-thread team (no helpers).
pub struct Team<'a> {
    state: Option<&'a State>,
    size: usize,
}

/// Run `body` with a team of `threads` members (the caller and `threads − 1` helpers).
pub fn with_team<R>(threads: usize, body: impl FnOnce(&Team) -> R) -> R {
    if threads <= 1 {
        return body(&Team::solo());
    }
    let state = State {
        epoch: AtomicUsize::new(0),
        done: AtomicUsize::new(0),
        job: UnsafeCell::new((None, 0)),
        quit: AtomicBool::new(false),
        panicked: AtomicBool::new(false),
    };
    std::thread::scope(|s| {
        for member in 1..threads {
            let st = &state;
            s.spawn(move || helper(st, member));
        }
        let team = Team {
            state: Some(&state),
            size: threads,
        };
        // Whatever happens in `body`, tell the helpers to leave (else the scope would
        // wait for them forever).
        struct Quit<'s>(&'s State);
        impl Drop for Quit<'_> {
            fn drop(&mut self) {
                self.0.quit.store(true, Ordering::Release);
            }
        }
        let _quit = Quit(&state);
        body(&team)
    })
}

/// Wait for `ready`: spin for [`SPIN_BEFORE_YIELD`] (the clock is read every 64 spins: a
/// spin-loop hint costs from a few to ~140 cycles depending on the CPU), then yield the
/// core between checks.
fn wait(mut ready: impl FnMut() -> bool) {
    let mut spins = 0u32;
    let mut start = None;
    while !ready() {
        spins = spins.wrapping_add(1);
        if !spins.is_multiple_of(64) {
            std::hint::spin_loop();
            continue;
        }
        let t0 = *start.get_or_insert_with(std::time::Instant::now);
        if t0.elapsed() < SPIN_BEFORE_YIELD {
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
}

/// The team size for a solver call: the caller's thread budget (rayon's, which
/// `--threads` sets), but never more than the machine's cores — spinning members that
/// outnumber the cores wait for each other's time slices (measured: `--threads 4` on 2
/// cores made top3d's 60×20×4 run 20× slower). The size changes no result.
pub fn team_size() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    rayon::current_num_threads().min(cores).max(1)
}

fn helper(st: &State, member: usize) {
    let mut seen = 0;
    loop {
        let mut quit = false;
        wait(|| {
            if st.epoch.load(Ordering::Acquire) != seen {
                return true;
            }
            quit = st.quit.load(Ordering::Acquire);
            quit
        });
        if quit && st.epoch.load(Ordering::Acquire) == seen {
            return;
        }
        seen = st.epoch.load(Ordering::Acquire);
        // SAFETY: the caller published the job before incrementing `epoch` (release,
        // observed above with acquire) and does not touch it until every helper has
        // incremented `done`; the closure outlives the job (the caller waits for `done`).
        #[allow(unsafe_code)]
        let (job, parts) = unsafe { *st.job.get() };
        if let Some(job) = job {
            if member < parts {
                #[allow(unsafe_code)]
                let f = unsafe { &*job };
                if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(member))).is_err() {
                    st.panicked.store(true, Ordering::Release);
                }
            }
        }
        st.done.fetch_add(1, Ordering::Release);
    }
}

impl<'a> Team<'a> {
    pub fn solo() -> Team<'static> {
        Team {
            state: None,
            size: 1,
        }
    }

    /// Run `f(part)` for `part in 0..parts` (`parts ≤ size`), part 0 on the caller;
    /// returns when all are done.
    pub fn run(&self, parts: usize, f: &(dyn Fn(usize) + Sync)) {
        let parts = parts.min(self.size);
        let Some(st) = self.state.filter(|_| parts > 1) else {
            for p in 0..parts {
                f(p);
            }
            return;
        };
        // SAFETY: lifetime erasure of `f`: this function does not return before every
        // helper has finished with the job (the `done` wait below), so `f` outlives every
        // use. No helper reads `job` now: all finished the previous job (same wait).
        #[allow(unsafe_code)]
        unsafe {
            let job: Job = std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f);
            *st.job.get() = (Some(job), parts);
        }
        st.done.store(0, Ordering::Relaxed);
        st.epoch.fetch_add(1, Ordering::Release);
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(0)));
        let helpers = self.size - 1;
        wait(|| st.done.load(Ordering::Acquire) == helpers);
        if let Err(e) = mine {
            std::panic::resume_unwind(e);
        }
        if st.panicked.load(Ordering::Acquire) {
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
        // in exactly one part's share; a panic would have propagated).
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
mod tests {
    use super::*;

    #[test]
    fn chunks_and_sums_do_not_depend_on_the_team_size() {
        let a: Vec<f64> = (0..100_000)
            .map(|i| ((i * 7919) % 1013) as f64 / 1013.0)
            .collect();
        let b: Vec<f64> = (0..100_000)
            .map(|i| ((i * 104729) % 997) as f64 / 997.0)
            .collect();
        let mut want = None;
        for threads in [1, 2, 3, 5] {
            let (d, v, sums) = with_team(threads, |team| {
                let mut v = a.clone();
                let mut w = b.clone();
                let sums = team.chunks([&mut v[..], &mut w[..]], 4096, |c, [x, y]| {
                    let mut s = 0.0;
                    for (p, q) in x.iter_mut().zip(y.iter_mut()) {
                        *p = *p * 2.0 + c as f64;
                        *q += *p;
                        s += *q;
                    }
                    s
                });
                // Many short jobs in a row (the solver's pattern).
                let mut d = 0.0;
                for _ in 0..200 {
                    d = team.dot(&v, &w);
                }
                (d, v, sums)
            });
            let got = (
                d.to_bits(),
                v,
                sums.iter().map(|s| s.to_bits()).collect::<Vec<_>>(),
            );
            match &want {
                None => want = Some(got),
                Some(w) => assert_eq!(w, &got, "{threads} threads"),
            }
        }
    }

    /// A thread budget above the core count (`--threads 64`) gives a team no larger than
    /// the machine: spinning members beyond the cores would wait on each other's slices.
    #[test]
    fn the_team_never_outnumbers_the_cores() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(64)
            .build()
            .expect("pool");
        let size = pool.install(team_size);
        assert!(
            size >= 1 && size <= cores,
            "team of {size} on {cores} cores"
        );
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool");
        assert_eq!(one.install(team_size), 1);
    }

    #[test]
    fn a_panic_in_a_helper_reaches_the_caller() {
        let r = std::panic::catch_unwind(|| {
            with_team(2, |team| {
                team.run(2, &|p| {
                    if p == 1 {
                        panic!("helper fails");
                    }
                })
            })
        });
        assert!(r.is_err());
    }
}
