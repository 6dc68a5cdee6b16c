//! An indexed binary min-heap with decrease-key, sized once for a map so it never allocates while
//! searching.
//!
//! Order: smaller `f`, then smaller `h`, then smaller `seq` (the order of insertion or last
//! improvement), so ties break the same way every run (DESIGN.md section 3).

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

#[cfg(test)]
mod tests {
    use super::*;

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
