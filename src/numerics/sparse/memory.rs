//! Heap bytes held by the sparse solvers, by part (for `rupture bench
//! lattice`'s memory breakdown; issue 26 item 2).  Counted from the
//! capacities of the buffers the solvers own, so the numbers are exact for
//! this crate's own buffers and a lower bound where faer owns the storage
//! (its symbolic analysis is counted through its public index arrays).
//!
//! A model's build also reports the end of each of its phases (assembly,
//! symbolic analysis, numeric factorization) to [`phase_end`]; an observer
//! installed on the thread ([`observe_phases`]) sees them, so that the bench
//! can measure the peak resident set of each phase.  Without an observer a
//! phase end does nothing.

use std::cell::RefCell;
use std::fmt;

/// What is called at the end of each phase of a build, with the phase's name.
pub type PhaseObserver = Box<dyn FnMut(&'static str)>;

thread_local! {
    static OBSERVER: RefCell<Option<PhaseObserver>> = const { RefCell::new(None) };
}

/// Install `observer` for this thread's builds (`None`: remove it); returns the previous one.
pub fn observe_phases(observer: Option<PhaseObserver>) -> Option<PhaseObserver> {
    OBSERVER.with(|o| std::mem::replace(&mut *o.borrow_mut(), observer))
}

/// Report that the build phase `name` ended (to this thread's observer, if any).
pub fn phase_end(name: &'static str) {
    OBSERVER.with(|o| {
        if let Some(f) = o.borrow_mut().as_mut() {
            f(name);
        }
    });
}

/// Bytes held by each part of a solver, largest first when displayed.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct MemoryParts {
    /// (part, bytes), in the order the solver lists them.
    pub parts: Vec<(&'static str, usize)>,
}

impl MemoryParts {
    /// Add one part.
    pub(super) fn push(&mut self, name: &'static str, bytes: usize) {
        self.parts.push((name, bytes));
    }

    /// Sum over the parts.
    pub fn total(&self) -> usize {
        self.parts.iter().map(|p| p.1).sum()
    }

    /// Bytes of the named part (0 when absent).
    pub fn get(&self, name: &str) -> usize {
        self.parts.iter().filter(|p| p.0 == name).map(|p| p.1).sum()
    }
}

impl fmt::Display for MemoryParts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = self.parts.clone();
        parts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        for (name, bytes) in parts {
            writeln!(f, "  {:>9.1} MB  {name}", bytes as f64 / 1e6)?;
        }
        write!(f, "  {:>9.1} MB  total", self.total() as f64 / 1e6)
    }
}

/// Heap bytes of a vector's allocation.
pub(super) fn vec_bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}
