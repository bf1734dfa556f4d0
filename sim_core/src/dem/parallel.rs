//! The parallel helpers of the DEM core: a fixed team of worker threads for the step's
//! fork-joins, and contiguous splitting of mutable slices.
//!
//! A step forks twice (integration, then the force kernel) and each half takes some tens of
//! microseconds, so what a fork-join costs matters. A work-stealing pool (rayon) lets its idle
//! worker fall asleep between the forks, and the futex wake-up and the yields around it took
//! about 17 % of the 2-thread bench run's CPU time (`perf record`, commit 76089bb). A [`Team`]
//! keeps its helpers spinning for [`Team::SPIN`] after each job, so the forks of consecutive
//! steps find them awake, and parks them after that, so an idle world (a node waiting for its
//! clock) does not burn a core. Task `k` always runs on the same thread (task 0 on the caller):
//! the integrator and the force kernel touch the same spheres from the same core.

use std::any::Any;
use std::cell::{Cell, UnsafeCell};
use std::marker::PhantomData;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

const IDLE: u8 = 0;
const POSTED: u8 = 1;
const EXIT: u8 = 2;

/// A job as a helper sees it: the task function with its lifetime erased (the poster waits for
/// the job to finish before the borrow ends).
#[derive(Clone, Copy)]
struct Job {
    tasks: *const (dyn Fn(usize) + Sync + 'static),
}

/// One helper's mailbox. `state` hands the job over (release on post, acquire on pick-up) and
/// back (release on finish, acquire on the poster's wait).
struct Mailbox {
    state: AtomicU8,
    job: UnsafeCell<Option<Job>>,
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

// SAFETY: `job` is written only by the poster while the state is IDLE and read only by the
// helper after it has seen POSTED, so the two never touch it at the same time; the task function
// behind the pointer is `Sync`.
unsafe impl Sync for Mailbox {}
unsafe impl Send for Mailbox {}

struct Helper {
    mailbox: Arc<Mailbox>,
    thread: Option<JoinHandle<()>>,
}

/// A fixed team of `size` threads: the caller plus `size - 1` helpers.
///
/// Not `Sync`: jobs are posted from one thread at a time, and a task cannot capture the team
/// (a task must be `Sync`), so a post never meets a helper that is still busy.
pub(crate) struct Team {
    helpers: Vec<Helper>,
    _one_poster: PhantomData<Cell<()>>,
}

impl Team {
    /// How long a helper spins for the next job before it parks.
    pub(crate) const SPIN: Duration = Duration::from_micros(200);

    /// A team of `size` threads (the caller counts as one; `size <= 1` spawns none).
    pub(crate) fn new(size: usize) -> std::io::Result<Team> {
        let mut helpers = Vec::with_capacity(size.saturating_sub(1));
        for k in 1..size.max(1) {
            let mailbox = Arc::new(Mailbox {
                state: AtomicU8::new(IDLE),
                job: UnsafeCell::new(None),
                panic: Mutex::new(None),
            });
            let theirs = Arc::clone(&mailbox);
            let thread = std::thread::Builder::new()
                .name(format!("dem-worker-{k}"))
                .spawn(move || serve(&theirs, k))?;
            helpers.push(Helper {
                mailbox,
                thread: Some(thread),
            });
        }
        Ok(Team {
            helpers,
            _one_poster: PhantomData,
        })
    }

    /// The caller alone (no helper threads).
    pub(crate) fn solo() -> Team {
        Team {
            helpers: Vec::new(),
            _one_poster: PhantomData,
        }
    }

    /// Threads in the team, the caller included.
    pub(crate) fn size(&self) -> usize {
        self.helpers.len() + 1
    }

    /// Runs `task(k)` for every `k < tasks`: thread `t` of the team runs the tasks `t`, `t +
    /// size`, ... in order, the caller being thread 0. Returns when all have finished; a panic
    /// in any task is re-raised here after every thread is done.
    pub(crate) fn for_each(&self, tasks: usize, task: &(dyn Fn(usize) + Sync)) {
        let size = self.size();
        let posted = self.helpers.len().min(tasks.saturating_sub(1));
        let run_stride = |first: usize| {
            let mut k = first;
            while k < tasks {
                task(k);
                k += size;
            }
        };
        let stride = &run_stride as &(dyn Fn(usize) + Sync);
        // SAFETY: only the lifetime is erased; `Wait` below does not let this function return
        // (or unwind) before every helper that got the pointer has finished with it.
        let erased: *const (dyn Fn(usize) + Sync + 'static) =
            unsafe { std::mem::transmute(stride as *const (dyn Fn(usize) + Sync)) };
        for h in &self.helpers[..posted] {
            // SAFETY: the helper is IDLE (every post is waited for), so it does not read `job`.
            unsafe { *h.mailbox.job.get() = Some(Job { tasks: erased }) };
            h.mailbox.state.store(POSTED, Ordering::Release);
            if let Some(t) = &h.thread {
                t.thread().unpark();
            }
        }
        let wait = Wait {
            helpers: &self.helpers[..posted],
        };
        run_stride(0);
        drop(wait);
        for h in &self.helpers[..posted] {
            if let Some(p) = h.mailbox.panic.lock().ok().and_then(|mut p| p.take()) {
                resume_unwind(p);
            }
        }
    }

    /// `f` of every item, in item order; item `k` runs on thread `k mod size`.
    pub(crate) fn map<T: Send, R: Send>(
        &self,
        items: Vec<T>,
        f: &(impl Fn(T) -> R + Sync),
    ) -> Vec<R> {
        if items.len() <= 1 || self.helpers.is_empty() {
            return items.into_iter().map(f).collect();
        }
        let n = items.len();
        let inputs: Vec<Mutex<Option<T>>> =
            items.into_iter().map(|t| Mutex::new(Some(t))).collect();
        let outputs: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
        self.for_each(n, &|k| {
            let item = inputs[k]
                .lock()
                .expect("unshared")
                .take()
                .expect("taken once");
            let r = f(item);
            *outputs[k].lock().expect("unshared") = Some(r);
        });
        outputs
            .into_iter()
            .map(|o| o.into_inner().expect("unshared").expect("every task ran"))
            .collect()
    }
}

/// Waits (on drop, so also while unwinding) until the posted helpers are idle again.
struct Wait<'a> {
    helpers: &'a [Helper],
}

impl Drop for Wait<'_> {
    fn drop(&mut self) {
        for h in self.helpers {
            let mut spins = 0u32;
            while h.mailbox.state.load(Ordering::Acquire) != IDLE {
                spins = spins.wrapping_add(1);
                if spins.is_multiple_of(256) {
                    // The helper may have been descheduled (more threads than cores).
                    std::thread::yield_now();
                } else {
                    std::hint::spin_loop();
                }
            }
            if std::thread::panicking() {
                // The caller's own task panicked and that panic goes on; a helper's panic of the
                // same job is dropped here, so it cannot surface in a later job.
                if let Ok(mut p) = h.mailbox.panic.lock() {
                    p.take();
                }
            }
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        for h in &mut self.helpers {
            h.mailbox.state.store(EXIT, Ordering::Release);
            if let Some(t) = h.thread.take() {
                t.thread().unpark();
                let _ = t.join();
            }
        }
    }
}

/// A helper's loop: run posted jobs with task offset `me`, spin [`Team::SPIN`] after each, then
/// park until the next post.
fn serve(mailbox: &Mailbox, me: usize) {
    let mut idle_since = Instant::now();
    let mut spins = 0u32;
    loop {
        match mailbox.state.load(Ordering::Acquire) {
            POSTED => {
                // SAFETY: POSTED was stored after the job was written, and the poster does not
                // touch `job` again until this helper stores IDLE.
                let job = unsafe { (*mailbox.job.get()).take() };
                if let Some(job) = job {
                    // SAFETY: the poster is waiting in `Wait::drop`, so the function lives.
                    let tasks = unsafe { &*job.tasks };
                    if let Err(p) = catch_unwind(AssertUnwindSafe(|| tasks(me))) {
                        if let Ok(mut slot) = mailbox.panic.lock() {
                            *slot = Some(p);
                        }
                    }
                }
                mailbox.state.store(IDLE, Ordering::Release);
                idle_since = Instant::now();
                spins = 0;
            }
            EXIT => return,
            _ => {
                spins = spins.wrapping_add(1);
                if spins.is_multiple_of(64) && idle_since.elapsed() > Team::SPIN {
                    // A post unparks, and an unpark before the park makes it return at once,
                    // so no post is missed.
                    std::thread::park();
                } else {
                    std::hint::spin_loop();
                }
            }
        }
    }
}

/// Splits the first `len` elements off `slice`, leaving the rest in it.
pub(crate) fn split_front<'a, T>(slice: &mut &'a mut [T], len: usize) -> &'a mut [T] {
    let (front, rest) = std::mem::take(slice).split_at_mut(len);
    *slice = rest;
    front
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn every_task_runs_once_on_its_thread_and_results_keep_item_order() {
        let team = Team::new(3).expect("spawn");
        assert_eq!(team.size(), 3);
        for round in 0..200 {
            let items: Vec<usize> = (0..7).collect();
            let out = team.map(items, &|k: usize| {
                let name = std::thread::current().name().map(str::to_owned);
                (k * 10 + round, name)
            });
            for (k, (v, name)) in out.iter().enumerate() {
                assert_eq!(*v, k * 10 + round);
                // Task k runs on thread k mod 3: 0 is the caller (the test thread).
                match k % 3 {
                    0 => assert_ne!(name.as_deref(), Some("dem-worker-1")),
                    t => assert_eq!(name.as_deref(), Some(format!("dem-worker-{t}").as_str())),
                }
            }
        }
    }

    #[test]
    fn parked_helpers_wake_for_the_next_job() {
        let team = Team::new(2).expect("spawn");
        let count = AtomicUsize::new(0);
        for _ in 0..3 {
            team.for_each(2, &|_| {
                count.fetch_add(1, Ordering::Relaxed);
            });
            std::thread::sleep(Team::SPIN * 5);
        }
        assert_eq!(count.load(Ordering::Relaxed), 6);
    }

    #[test]
    fn a_panic_in_a_helper_reaches_the_caller_and_the_team_still_works() {
        let team = Team::new(2).expect("spawn");
        let caught = catch_unwind(AssertUnwindSafe(|| {
            team.for_each(2, &|k| {
                if k == 1 {
                    panic!("task 1 failed");
                }
            })
        }));
        let message = caught.expect_err("the helper's panic is re-raised");
        assert_eq!(message.downcast_ref::<&str>(), Some(&"task 1 failed"));
        assert_eq!(team.map(vec![1, 2], &|x: i32| x * 2), vec![2, 4]);
        // Both tasks panic: the caller's panic is the one raised, and the helper's does not
        // reappear in the next job.
        let caught = catch_unwind(AssertUnwindSafe(|| {
            team.for_each(2, &|k| panic!("task {k} failed"))
        }));
        let message = caught.expect_err("the caller's panic");
        assert_eq!(
            message.downcast_ref::<String>().map(String::as_str),
            Some("task 0 failed")
        );
        team.for_each(2, &|_| {});
    }
}
