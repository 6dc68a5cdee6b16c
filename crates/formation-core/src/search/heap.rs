//! The open lists of the searches (DESIGN.md section 3).
//!
//! - [`IndexedHeap`]: an indexed binary min-heap with decrease-key for the lattice search, sized
//!   once for a map so it never allocates while searching. Order: smaller `f`, then smaller `h`,
//!   then smaller `seq` (the order of insertion or last improvement), so ties break the same way
//!   every run.
//! - [`QuadHeap`]: a 4-ary min-heap of `u128` keys for the jump search and the subgoal-graph
//!   query (keys are unique there, so the order is total and the same every run).

const NOT_IN_HEAP: u32 = u32::MAX;

#[derive(Debug, Clone, Copy)]
pub(crate) struct Entry {
    pub f: f64,
    pub h: f64,
    pub seq: u32,
    pub node: u32,
}

impl Entry {
    #[inline]
    fn before(&self, other: &Entry) -> bool {
        if self.f != other.f {
            return self.f < other.f;
        }
        if self.h != other.h {
            return self.h < other.h;
        }
        self.seq < other.seq
    }
}

#[derive(Debug, Clone, Default)]
pub(crate) struct IndexedHeap {
    entries: Vec<Entry>,
    /// Position of each node in `entries`, or `NOT_IN_HEAP`.
    pos: Vec<u32>,
}

impl IndexedHeap {
    /// A heap for node ids `0..nodes`, with room for all of them.
    pub fn with_nodes(nodes: usize) -> Self {
        IndexedHeap {
            entries: Vec::with_capacity(nodes),
            pos: vec![NOT_IN_HEAP; nodes],
        }
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.entries.capacity() * std::mem::size_of::<Entry>() + self.pos.capacity() * 4
    }

    pub fn clear(&mut self) {
        for e in &self.entries {
            self.pos[e.node as usize] = NOT_IN_HEAP;
        }
        self.entries.clear();
    }

    /// Inserts `e`, or moves its node to the new key if it is already queued.
    pub fn push_or_update(&mut self, e: Entry) {
        let p = self.pos[e.node as usize];
        if p == NOT_IN_HEAP {
            let i = self.entries.len();
            self.entries.push(e);
            self.pos[e.node as usize] = i as u32;
            self.sift_up(i);
        } else {
            let i = p as usize;
            let old = self.entries[i];
            self.entries[i] = e;
            if e.before(&old) {
                self.sift_up(i);
            } else {
                self.sift_down(i);
            }
        }
    }

    pub fn pop(&mut self) -> Option<Entry> {
        let top = *self.entries.first()?;
        let last = self.entries.pop()?;
        self.pos[top.node as usize] = NOT_IN_HEAP;
        if !self.entries.is_empty() {
            self.entries[0] = last;
            self.pos[last.node as usize] = 0;
            self.sift_down(0);
        }
        Some(top)
    }

    fn sift_up(&mut self, mut i: usize) {
        let e = self.entries[i];
        while i > 0 {
            let parent = (i - 1) / 2;
            let pe = self.entries[parent];
            if !e.before(&pe) {
                break;
            }
            self.entries[i] = pe;
            self.pos[pe.node as usize] = i as u32;
            i = parent;
        }
        self.entries[i] = e;
        self.pos[e.node as usize] = i as u32;
    }

    fn sift_down(&mut self, mut i: usize) {
        let n = self.entries.len();
        let e = self.entries[i];
        loop {
            let l = 2 * i + 1;
            if l >= n {
                break;
            }
            let r = l + 1;
            let c = if r < n && self.entries[r].before(&self.entries[l]) {
                r
            } else {
                l
            };
            let ce = self.entries[c];
            if !ce.before(&e) {
                break;
            }
            self.entries[i] = ce;
            self.pos[ce.node as usize] = i as u32;
            i = c;
        }
        self.entries[i] = e;
        self.pos[e.node as usize] = i as u32;
    }
}

/// A 4-ary min-heap of `u128` keys (Johnson 1975).
///
/// Why not `BinaryHeap`: a pop walks from the root to a leaf, and each level's loads wait for the
/// previous level's comparison. With 4 children per node the walk has half the levels, the four
/// children are 64 contiguous bytes (loaded together), and the least of them is chosen without
/// branches (a tournament of two comparisons), so a pop from a heap larger than the first-level
/// cache costs about half the dependent misses and no mispredicted branches. It grows only past
/// its capacity.
///
/// With `FRONT`, one key no larger than any in the heap sits in front of it: a key pushed below
/// everything held goes there, and the next pop takes it without touching the heap. A best-first
/// search with a strong heuristic pushes such keys all the time (a child on the same `f` with a
/// larger `g` is the next to expand): on the subgoal graph's random 40 % maps most pushes rise to
/// the root and most pops then come from the front. The order of pops is the heap's either way
/// (the front is the least key). Without `FRONT` (the jump search: fewer such pushes, where the
/// extra test per push and pop costs about 2 % of its instructions) there is no front slot.
#[derive(Debug, Clone, Default)]
pub(crate) struct QuadHeap<const FRONT: bool = false> {
    keys: Vec<u128>,
    /// The least key held, outside `keys`, when `has_front` (as two halves, high first: the
    /// heap keeps 8-byte alignment, so the structs that hold one keep their layout).
    front: [u64; 2],
    has_front: bool,
}

impl<const FRONT: bool> QuadHeap<FRONT> {
    /// An empty heap with room for `n` keys.
    pub fn with_capacity(n: usize) -> Self {
        QuadHeap {
            keys: Vec::with_capacity(n),
            front: [0; 2],
            has_front: false,
        }
    }

    /// Keys it has room for without growing (the front slot not counted: while `len` is below
    /// this, a push does not allocate).
    pub fn capacity(&self) -> usize {
        self.keys.capacity()
    }

    /// Empties the heap (capacity kept).
    pub fn clear(&mut self) {
        self.keys.clear();
        self.has_front = false;
    }

    /// Keys held.
    pub fn len(&self) -> usize {
        self.keys.len() + usize::from(FRONT && self.has_front)
    }

    /// Room for at least `additional` more keys (grows only if needed).
    pub fn reserve(&mut self, additional: usize) {
        self.keys.reserve(additional);
    }

    /// Keeps only the keys `keep` accepts, in place, then restores the heap order bottom-up
    /// (Floyd: linear in the keys kept).
    pub fn retain(&mut self, mut keep: impl FnMut(&u128) -> bool) {
        if FRONT && self.has_front && !keep(&self.front()) {
            self.has_front = false;
        }
        self.keys.retain(keep);
        let n = self.keys.len();
        if n < 2 {
            return;
        }
        for i in (0..=(n - 2) / 4).rev() {
            let key = self.keys[i];
            let mut at = i;
            loop {
                let first = 4 * at + 1;
                if first >= n {
                    break;
                }
                let mut c = first;
                for j in first + 1..(first + 4).min(n) {
                    if self.keys[j] < self.keys[c] {
                        c = j;
                    }
                }
                if self.keys[c] >= key {
                    break;
                }
                self.keys[at] = self.keys[c];
                at = c;
            }
            self.keys[at] = key;
        }
    }

    /// Adds `key`.
    #[inline(always)]
    pub fn push(&mut self, key: u128) {
        if !FRONT {
            self.push_heap(key);
        } else if self.has_front {
            // The larger of the two goes into the heap.
            if key < self.front() {
                let old = self.front();
                self.set_front(key);
                self.push_heap(old);
            } else {
                self.push_heap(key);
            }
        } else if self.keys.first().is_none_or(|&least| key < least) {
            self.set_front(key);
            self.has_front = true;
        } else {
            self.push_heap(key);
        }
    }

    #[inline(always)]
    fn front(&self) -> u128 {
        u128::from(self.front[0]) << 64 | u128::from(self.front[1])
    }

    #[inline(always)]
    fn set_front(&mut self, key: u128) {
        self.front = [(key >> 64) as u64, key as u64];
    }

    #[inline(always)]
    fn push_heap(&mut self, key: u128) {
        let i = self.keys.len();
        self.keys.push(key);
        self.sift_up(i, key);
    }

    #[inline]
    fn sift_up(&mut self, mut i: usize, key: u128) {
        while i > 0 {
            let parent = (i - 1) / 4;
            let p = self.keys[parent];
            if p <= key {
                break;
            }
            self.keys[i] = p;
            i = parent;
        }
        self.keys[i] = key;
    }

    /// Takes the smallest key.
    #[inline]
    pub fn pop(&mut self) -> Option<u128> {
        if FRONT && self.has_front {
            self.has_front = false;
            return Some(self.front());
        }
        let last = self.keys.pop()?;
        let n = self.keys.len();
        if n == 0 {
            return Some(last);
        }
        let top = self.keys[0];
        // The hole goes from the root down along the least children to a leaf (no comparison
        // with `last` on the way: it came from the bottom, so it usually belongs near there),
        // then `last` fills it and moves up as far as it must.
        let mut i = 0;
        loop {
            let first = 4 * i + 1;
            if first + 4 <= n {
                let k = &self.keys[first..first + 4];
                let a = (k[1] < k[0]) as usize;
                let b = 2 + (k[3] < k[2]) as usize;
                let c = if k[b] < k[a] { b } else { a };
                self.keys[i] = k[c];
                i = first + c;
            } else {
                if first < n {
                    let mut c = first;
                    for j in first + 1..n {
                        if self.keys[j] < self.keys[c] {
                            c = j;
                        }
                    }
                    self.keys[i] = self.keys[c];
                    i = c;
                }
                break;
            }
        }
        self.sift_up(i, last);
        Some(top)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against a sorted oracle: random pushes and pops, keys spread over all 128 bits or
    /// clustered (many equal), over several reuses of one heap.
    #[test]
    fn quad_heap_pops_in_key_order() {
        pops_in_key_order::<false>();
        pops_in_key_order::<true>();
    }

    fn pops_in_key_order<const F: bool>() {
        let mut next = crate::test_rng::xorshift(0x4a7);
        let mut heap = QuadHeap::<F>::with_capacity(16);
        for round in 0..30 {
            heap.clear();
            let mut oracle: Vec<u128> = Vec::new();
            let mut popped = 0;
            for _ in 0..3000 {
                if next() % 5 < 3 {
                    let key = if round % 2 == 0 {
                        (next() as u128) << 64 | next() as u128
                    } else {
                        (next() % 40) as u128
                    };
                    heap.push(key);
                    oracle.push(key);
                } else {
                    oracle.sort_unstable_by(|a, b| b.cmp(a));
                    assert_eq!(heap.pop(), oracle.pop(), "round {round}");
                    popped += 1;
                }
            }
            oracle.sort_unstable_by(|a, b| b.cmp(a));
            while let Some(want) = oracle.pop() {
                assert_eq!(heap.pop(), Some(want));
            }
            assert_eq!(heap.pop(), None);
            assert!(popped > 1000);
        }
    }

    /// The best-first pattern the front slot serves, against a sorted oracle: after each pop,
    /// pushes that are mostly below everything held (often several in a row, so the front key
    /// moves into the heap), some above; now and then a `retain` that may drop the front key.
    #[test]
    fn quad_heap_front_slot_keeps_order() {
        front_slot_keeps_order::<false>();
        front_slot_keeps_order::<true>();
    }

    fn front_slot_keeps_order<const F: bool>() {
        let mut next = crate::test_rng::xorshift(0xf20);
        let mut heap = QuadHeap::<F>::with_capacity(4);
        let mut oracle: Vec<u128> = Vec::new();
        let mut base = 1u128 << 40;
        let mut below = 0;
        for step in 0..20_000 {
            for _ in 0..next() % 4 {
                let key = if next() % 4 == 0 {
                    base + (next() % 5000) as u128
                } else {
                    below += 1;
                    base - 1 - (next() % 3) as u128
                };
                base = base.min(key);
                heap.push(key);
                oracle.push(key);
            }
            if step % 997 == 0 {
                let modulus = 2 + (next() % 3) as u128;
                heap.retain(|k| k % modulus != 0);
                oracle.retain(|k| k % modulus != 0);
            }
            oracle.sort_unstable_by(|a, b| b.cmp(a));
            assert_eq!(heap.len(), oracle.len());
            assert_eq!(heap.pop(), oracle.pop(), "step {step}");
        }
        oracle.sort_unstable_by(|a, b| b.cmp(a));
        while let Some(want) = oracle.pop() {
            assert_eq!(heap.pop(), Some(want));
        }
        assert_eq!(heap.pop(), None);
        assert!(below > 10_000);
    }

    /// `retain` against a filtered, sorted oracle: the kept keys pop in order, the others never.
    #[test]
    fn quad_heap_retain_keeps_order() {
        retain_keeps_order::<false>();
        retain_keeps_order::<true>();
    }

    fn retain_keeps_order<const F: bool>() {
        let mut next = crate::test_rng::xorshift(0x51);
        let mut heap = QuadHeap::<F>::with_capacity(8);
        for round in 0..40 {
            heap.clear();
            let mut oracle: Vec<u128> = Vec::new();
            for _ in 0..(round * 37 % 500) {
                let key = (next() % 1000) as u128;
                heap.push(key);
                oracle.push(key);
            }
            let modulus = 2 + round as u128 % 5;
            heap.retain(|k| k % modulus != 0);
            oracle.retain(|k| k % modulus != 0);
            assert_eq!(heap.len(), oracle.len());
            oracle.sort_unstable();
            for want in oracle {
                assert_eq!(heap.pop(), Some(want), "round {round}");
            }
            assert_eq!(heap.pop(), None);
        }
    }

    #[test]
    fn pops_in_key_order_with_updates() {
        let mut h = IndexedHeap::with_nodes(100);
        let mut seed = 7u64;
        let mut keys = vec![f64::INFINITY; 100];
        for step in 0..500u32 {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            let node = ((seed >> 33) % 100) as u32;
            let f = ((seed >> 20) % 1000) as f64;
            if f < keys[node as usize] {
                keys[node as usize] = f;
                h.push_or_update(Entry {
                    f,
                    h: 0.0,
                    seq: step,
                    node,
                });
            }
        }
        let mut last = f64::NEG_INFINITY;
        let mut count = 0;
        while let Some(e) = h.pop() {
            assert!(e.f >= last);
            assert_eq!(e.f, keys[e.node as usize]);
            last = e.f;
            count += 1;
        }
        assert_eq!(count, keys.iter().filter(|k| k.is_finite()).count());
    }
}
