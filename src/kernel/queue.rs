//! The kernel's queues.
//!
//! * [`DriveTick`]: the one slow-timescale load-drive tick the kernel holds
//!   at a time (see [`crate::kernel`]: the drive is planned one tick ahead,
//!   once the cascade is over, so no priority queue is needed).
//! * [`CascadeQueue`]: fast-timescale threshold exceedances, most exceeding
//!   first, ordered by the exceedance ratio `stress / threshold` with ties
//!   broken by the lower element id; each element is queued at most once.
//!   Because every key is unique and the order is total, the pop order is
//!   independent of the insertion order. The kernel replaces the whole queue
//!   by each report of the handler ([`CascadeQueue::replace_with`]): the
//!   report's vector itself becomes the queue, ordered once: in O(k) when the
//!   handler reports in queue order or its reverse (the global fiber bundle
//!   reports in threshold order), else by one sort. There is no hashing and,
//!   once the buffers have grown, no allocation.

use std::cmp::{Ordering, Reverse};

use super::handler::{ElementId, Exceedance};

/// A drive tick, planned and waiting to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveTick {
    /// Tick number, from 1.
    pub tick: u64,
    /// Simulation time at which the tick applies.
    pub time: f64,
    /// Drive level (load) to apply.
    pub load: f64,
    /// Quasi-static extremal drive: the element this load brings to its threshold.
    pub trigger: Option<ElementId>,
}

/// Priority of an exceedance: the ratio, then the lower element id.
#[derive(Debug, Clone, Copy)]
pub struct CascadeKey {
    /// Exceedance ratio stress / threshold.
    pub ratio: f64,
    /// The element, ordered so that the lower id wins a tie.
    pub element: Reverse<ElementId>,
}

impl PartialEq for CascadeKey {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for CascadeKey {}
impl PartialOrd for CascadeKey {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for CascadeKey {
    fn cmp(&self, other: &Self) -> Ordering {
        self.ratio
            .total_cmp(&other.ratio)
            .then(self.element.cmp(&other.element))
    }
}

/// Fast-timescale queue of threshold exceedances, most exceeding first.
#[derive(Debug, Default)]
pub struct CascadeQueue {
    /// The queued exceedances in ascending queue order: the most exceeding last.
    items: Vec<Exceedance>,
    /// Elements queued with an explicit priority ratio (the drive trigger).
    explicit: Vec<(ElementId, f64)>,
}

impl CascadeQueue {
    /// An empty queue.
    pub fn new() -> Self {
        Self::default()
    }

    /// The priority of a queued exceedance.
    fn key(&self, e: &Exceedance) -> CascadeKey {
        let ratio = self
            .explicit
            .iter()
            .find(|(element, _)| *element == e.element)
            .map_or_else(|| e.ratio(), |&(_, r)| r);
        CascadeKey {
            ratio,
            element: Reverse(e.element),
        }
    }

    /// Replace the queue by `report`, whose elements must be distinct (a
    /// handler reports each exceeding element once). The report's vector
    /// becomes the queue and `report` is left empty, holding the queue's old
    /// buffer: O(k) when the report is in queue order or its reverse, one
    /// sort otherwise; no allocation.
    pub fn replace_with(&mut self, report: &mut Vec<Exceedance>) {
        self.explicit.clear();
        std::mem::swap(&mut self.items, report);
        report.clear();
        let key = |e: &Exceedance| CascadeKey {
            ratio: e.ratio(),
            element: Reverse(e.element),
        };
        let items = &mut self.items;
        if items.windows(2).all(|w| key(&w[0]) <= key(&w[1])) {
            return;
        }
        if items.windows(2).all(|w| key(&w[0]) >= key(&w[1])) {
            items.reverse();
        } else {
            items.sort_unstable_by_key(key);
        }
    }

    /// Queue (or update) the exceedance of an element.
    pub fn push(&mut self, exceedance: Exceedance) {
        self.push_with_ratio(exceedance, exceedance.ratio());
    }

    /// Queue (or update) an exceedance with an explicit priority ratio: O(k).
    pub fn push_with_ratio(&mut self, exceedance: Exceedance, ratio: f64) {
        let element = exceedance.element;
        self.items.retain(|q| q.element != element);
        self.explicit.retain(|(e, _)| *e != element);
        if ratio.to_bits() != exceedance.ratio().to_bits() {
            self.explicit.push((element, ratio));
        }
        let key = self.key(&exceedance);
        let at = self.items.partition_point(|q| self.key(q) < key);
        self.items.insert(at, exceedance);
    }

    /// Remove and return the most exceeding element.
    pub fn pop(&mut self) -> Option<Exceedance> {
        self.items.pop()
    }

    /// Move every queued exceedance into `out`, most exceeding first; when
    /// `out` is empty, its buffer and the queue's are swapped (no copy).
    pub fn drain_into(&mut self, out: &mut Vec<Exceedance>) {
        self.explicit.clear();
        if out.is_empty() {
            std::mem::swap(out, &mut self.items);
            out.reverse();
        } else {
            out.extend(self.items.drain(..).rev());
        }
    }

    /// True if the element is queued (a scan: the queue holds one report).
    pub fn contains(&self, element: ElementId) -> bool {
        self.items.iter().any(|q| q.element == element)
    }

    /// Drop every queued exceedance.
    pub fn clear(&mut self) {
        self.items.clear();
        self.explicit.clear();
    }

    /// Number of queued exceedances.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when the cascade is over.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ex(element: ElementId, stress: f64) -> Exceedance {
        Exceedance {
            element,
            stress,
            threshold: 1.0,
        }
    }

    /// `list` in queue order (most exceeding first), or reversed.
    fn sorted_by_key(list: &[Exceedance], reverse: bool) -> Vec<Exceedance> {
        let mut v = list.to_vec();
        v.sort_by(|a, b| {
            b.ratio()
                .total_cmp(&a.ratio())
                .then(a.element.cmp(&b.element))
        });
        if reverse {
            v.reverse();
        }
        v
    }

    /// Pushing a queued element again replaces its exceedance and priority.
    #[test]
    fn push_updates_a_queued_element() {
        let mut q = CascadeQueue::new();
        q.replace_with(&mut vec![ex(1, 2.0), ex(2, 3.0)]);
        q.push(ex(1, 4.0));
        assert_eq!(q.len(), 2);
        q.push_with_ratio(ex(3, 0.5), 1.0);
        assert!(q.contains(3));
        let order: Vec<_> = std::iter::from_fn(|| q.pop().map(|e| (e.element, e.stress))).collect();
        assert_eq!(order, vec![(1, 4.0), (2, 3.0), (3, 0.5)]);
    }

    proptest! {
        /// The cascade pop order does not depend on the insertion order.
        #[test]
        fn cascade_order_independent_of_insertion(
            ratios in proptest::collection::vec(0u8..5, 1..40),
            perm_seed in any::<u64>(),
        ) {
            let ex: Vec<Exceedance> = ratios.iter().enumerate().map(|(i, &r)| Exceedance {
                element: i as ElementId,
                stress: 1.0 + f64::from(r),
                threshold: 1.0,
            }).collect();
            let mut shuffled = ex.clone();
            // Fisher–Yates with a tiny LCG: a deterministic permutation per case.
            let mut s = perm_seed | 1;
            for i in (1..shuffled.len()).rev() {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                shuffled.swap(i, (s >> 33) as usize % (i + 1));
            }
            let order = |list: &[Exceedance]| {
                let mut q = CascadeQueue::new();
                list.iter().for_each(|&e| q.push(e));
                std::iter::from_fn(|| q.pop().map(|e| e.element)).collect::<Vec<_>>()
            };
            let a = order(&ex);
            prop_assert_eq!(&a, &order(&shuffled));
            // and it is "largest ratio first, lower id on ties"
            let mut expected: Vec<ElementId> = (0..ex.len() as ElementId).collect();
            expected.sort_by(|&i, &j| ratios[j as usize].cmp(&ratios[i as usize]).then(i.cmp(&j)));
            prop_assert_eq!(&a, &expected);
            // replace_with + drain_into give the same order as pushes and pops
            for report in [shuffled.clone(), sorted_by_key(&shuffled, false), sorted_by_key(&shuffled, true)] {
                let mut q = CascadeQueue::new();
                let mut report = report;
                q.replace_with(&mut report);
                prop_assert!(report.is_empty());
                let mut drained = Vec::new();
                q.drain_into(&mut drained);
                prop_assert!(q.is_empty());
                prop_assert_eq!(drained.iter().map(|e| e.element).collect::<Vec<_>>(), expected.clone());
            }
        }
    }
}
