//! The team's tests. Miri runs them (`cargo +nightly miri test --lib fem::team`), with
//! smaller vectors under `cfg(miri)`. They build teams of a given size (`with_members`),
//! so real helpers run on any machine, a one-core one (or Miri's) included.

use super::*;

/// Vector length of the tests: above [`MIN_PARALLEL_LEN`] so that jobs are handed out,
/// and small enough for Miri.
const LEN: usize = if cfg!(miri) {
    3 * MIN_PARALLEL_LEN
} else {
    100_000
};
/// Jobs in a row in the tests (the solver's pattern: many short ones).
const JOBS: usize = if cfg!(miri) { 6 } else { 200 };

fn vectors() -> (Vec<f64>, Vec<f64>) {
    let a = (0..LEN)
        .map(|i| ((i * 7919) % 1013) as f64 / 1013.0)
        .collect();
    let b = (0..LEN)
        .map(|i| ((i * 104729) % 997) as f64 / 997.0)
        .collect();
    (a, b)
}

/// Chunked passes and sums of one team, as bits.
fn work(team: &Team, a: &[f64], b: &[f64]) -> (u64, Vec<f64>, Vec<u64>) {
    let mut v = a.to_vec();
    let mut w = b.to_vec();
    let sums = team.chunks([&mut v[..], &mut w[..]], 4096, |c, [x, y]| {
        let mut s = 0.0;
        for (p, q) in x.iter_mut().zip(y.iter_mut()) {
            *p = *p * 2.0 + c as f64;
            *q += *p;
            s += *q;
        }
        s
    });
    let mut d = 0.0;
    for _ in 0..JOBS {
        d = team.dot(&v, &w);
    }
    (d.to_bits(), v, sums.iter().map(|s| s.to_bits()).collect())
}

#[test]
fn chunks_and_sums_do_not_depend_on_the_team_size() {
    let (a, b) = vectors();
    let want = work(&Team::solo(), &a, &b);
    for threads in [2, 3, 5] {
        let got = with_members(threads, &Pace::default(), |team| work(team, &a, &b));
        assert_eq!(want, got, "{threads} threads");
    }
}

/// The solo fallback runs the same parts on the caller: the same bits.
#[test]
fn the_solo_fallback_gives_the_same_bits() {
    let (a, b) = vectors();
    let want = work(&Team::solo(), &a, &b);
    let pace = Pace::default();
    {
        let mut s = pace.state.lock().unwrap();
        s.solo_until = Some(Instant::now() + Duration::from_secs(3600));
    }
    let got = with_members(2, &pace, |team| work(team, &a, &b));
    assert_eq!(want, got);
}

/// Helpers that parked between jobs (the caller slept past `SPIN_BEFORE_PARK`) are woken
/// for the next one, and the caller parks and is woken while a helper finishes.
#[test]
fn parked_members_are_woken() {
    let (a, b) = vectors();
    let want = Team::solo().dot(&a, &b);
    with_members(2, &Pace::default(), |team| {
        assert_eq!(team.size(), 2);
        for _ in 0..3 {
            std::thread::sleep(SPIN_BEFORE_PARK * 4);
            assert_eq!(team.dot(&a, &b).to_bits(), want.to_bits());
            // Part 1 takes long: the caller waits for it past its spin.
            team.run(2, &|p| {
                if p == 1 {
                    std::thread::sleep(SPIN_BEFORE_PARK * 4);
                }
            });
        }
    });
}

/// While the caller is busy with part 0, a helper takes part 1 (the caller waits in part
/// 0 until part 1 has started, which only a helper can do).
#[test]
fn a_helper_runs_the_part_the_caller_is_not_free_for() {
    let started = AtomicBool::new(false);
    let caller = std::thread::current().id();
    let on_helper = AtomicBool::new(false);
    with_members(2, &Pace::default(), |team| {
        team.run(2, &|p| {
            if p == 1 {
                on_helper.store(std::thread::current().id() != caller, SeqCst);
                started.store(true, SeqCst);
            } else {
                let t0 = Instant::now();
                while !started.load(SeqCst) && t0.elapsed() < Duration::from_secs(30) {
                    std::thread::yield_now();
                }
            }
        })
    });
    assert!(started.load(SeqCst) && on_helper.load(SeqCst));
}

/// A thread budget above the core count (`--threads 64`) gives a team no larger than
/// the machine: spinning members beyond the cores would wait on each other's slices.
#[test]
fn the_team_never_outnumbers_the_cores() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let size = team_size(64);
    assert!(
        (1..=cores).contains(&size),
        "team of {size} on {cores} cores"
    );
    assert_eq!(team_size(1), 1);
    assert_eq!(team_size(0), 1);
    let members = with_team(64, &Pace::default(), |team| team.size());
    assert!(members <= cores);
}

#[test]
fn a_panic_in_a_helper_reaches_the_caller() {
    let r = std::panic::catch_unwind(|| {
        with_members(2, &Pace::default(), |team| {
            assert_eq!(team.size(), 2);
            team.run(2, &|p| {
                if p == 1 {
                    panic!("a part fails");
                }
            })
        })
    });
    assert!(r.is_err());
}

#[test]
fn a_panic_in_the_callers_part_waits_for_the_helpers_and_propagates() {
    let r = std::panic::catch_unwind(|| {
        with_members(2, &Pace::default(), |team| {
            team.run(2, &|p| {
                if p == 0 {
                    panic!("the caller's part fails");
                }
            })
        })
    });
    assert!(r.is_err());
}

/// A part is claimed once per job, and a helper holding an old job's ticket cannot claim
/// a part of a later job (it would read the wrong job).
#[test]
fn claims_are_once_per_job_and_stale_tickets_fail() {
    let claims = [AtomicUsize::new(0), AtomicUsize::new(0)];
    let claim = |p: usize, t: usize| claims[p].fetch_max(t, SeqCst) < t;
    let (t1, t2) = ((1 << PARTS_BITS) | 2, (2 << PARTS_BITS) | 2);
    assert!(claim(1, t1));
    assert!(!claim(1, t1));
    assert!(claim(1, t2));
    assert!(!claim(1, t1), "a stale ticket claims nothing");
    assert_eq!(claims[1].load(SeqCst), t2, "and leaves the claim as it was");
}

/// The pace: helpers that cost more than they save send the team solo, for a period that
/// doubles while they keep losing; a window they win resets it.
#[test]
fn the_pace_goes_solo_when_helpers_do_not_pay() {
    let t0 = Instant::now();
    let mut s = PaceState::default();
    let us = Duration::from_micros;
    // Winning jobs: 10 µs alone each for 2 parts, done in 6.
    for _ in 0..WINDOW {
        s.record(t0, 2, us(10), us(6));
    }
    assert!(!s.solo(t0));
    // One job whose helper was late by more than the loss limit.
    s.record(t0, 2, us(10), LOSS_LIMIT + us(30));
    assert!(s.solo(t0) && !s.solo(t0 + SOLO_FIRST));
    // A window of small losses (the caller did the helper's part itself each time).
    let later = t0 + SOLO_FIRST;
    for _ in 0..WINDOW {
        s.record(later, 2, us(10), us(21));
    }
    assert!(s.solo(later + SOLO_FIRST) && !s.solo(later + 2 * SOLO_FIRST));
    // Winning again resets the period.
    let again = later + 2 * SOLO_FIRST;
    for _ in 0..WINDOW {
        s.record(again, 2, us(10), us(6));
    }
    assert_eq!(s.backoff, SOLO_FIRST);
}
