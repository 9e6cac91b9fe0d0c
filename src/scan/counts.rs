//! Per-id packet counters cheap enough to update for every packet of a 19-million-packet scan.

use std::collections::BTreeMap;

use onesite_rxp::assembler::MAX_COUNTED_IDS;
use onesite_rxp::PacketId;

/// Slots of the direct-mapped table (a stream uses a few dozen ids).
const SLOTS: usize = 256;

/// Slot of `id` (multiplicative hashing of the id word: ids that differ in a few bits spread).
#[inline]
fn slot_of(id: PacketId) -> usize {
    let word = (u32::from(id.main) << 16) | u32::from(id.sub);
    (word.wrapping_mul(0x9E37_79B1) >> 24) as usize
}

/// Packets counted by id: a direct-mapped table for the ids a stream repeats, a map for ids
/// that collide in it; at most [`MAX_COUNTED_IDS`] distinct ids, the rest counted together.
#[derive(Debug, Clone)]
pub struct PacketCounts {
    /// (id, count); count 0 = empty slot.
    slots: [(PacketId, u64); SLOTS],
    spill: BTreeMap<PacketId, u64>,
    distinct: usize,
    other: u64,
}

impl Default for PacketCounts {
    fn default() -> Self {
        Self {
            slots: [(PacketId::new(0, 0), 0); SLOTS],
            spill: BTreeMap::new(),
            distinct: 0,
            other: 0,
        }
    }
}

impl PacketCounts {
    /// Counts one packet of `id`.
    #[inline]
    pub fn add(&mut self, id: PacketId) {
        self.add_n(id, 1);
    }

    /// Counts `n` packets of `id` (the same as `n` times [`PacketCounts::add`]).
    #[inline]
    pub fn add_n(&mut self, id: PacketId, n: u64) {
        if n == 0 {
            return;
        }
        let slot = &mut self.slots[slot_of(id)];
        if slot.1 > 0 && slot.0 == id {
            slot.1 += n;
        } else if let Some(c) = self.spill.get_mut(&id) {
            *c += n;
        } else if self.distinct >= MAX_COUNTED_IDS {
            self.other += n;
        } else if slot.1 == 0 {
            *slot = (id, n);
            self.distinct += 1;
        } else {
            self.spill.insert(id, n);
            self.distinct += 1;
        }
    }

    /// Counts by id.
    pub fn map(&self) -> BTreeMap<PacketId, u64> {
        let mut m = self.spill.clone();
        m.extend(self.slots.iter().filter(|s| s.1 > 0).copied());
        m
    }

    /// Packets whose id did not fit in the table any more.
    pub fn other(&self) -> u64 {
        self.other
    }

    /// `earlier + (self - base)`: the counts of a stream decoded in two ranges, `self` having
    /// counted `base` before its own range began. `None` when that cannot be the table one
    /// decoder would have filled (ids beyond [`MAX_COUNTED_IDS`] in either range).
    pub fn joined(&self, earlier: &Self, base: &Self) -> Option<Self> {
        if self.other != base.other {
            return None;
        }
        let mut joined = earlier.clone();
        let before = base.map();
        let known = earlier.map();
        for (id, n) in self.map() {
            let added = n - before.get(&id).copied().unwrap_or(0);
            if added == 0 {
                continue;
            }
            if !known.contains_key(&id) && joined.distinct >= MAX_COUNTED_IDS {
                return None;
            }
            joined.add_n(id, added);
        }
        Some(joined)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_collisions_and_the_overflow() {
        let mut c = PacketCounts::default();
        // Two ids that share a slot.
        let a = PacketId::new(10, 2);
        let b = (0..u16::MAX)
            .map(|sub| PacketId::new(77, sub))
            .find(|&b| slot_of(b) == slot_of(a))
            .unwrap();
        for _ in 0..3 {
            c.add(a);
        }
        c.add(b);
        c.add(b);
        let m = c.map();
        assert_eq!(m.get(&a), Some(&3));
        assert_eq!(m.get(&b), Some(&2));
        for k in 0..MAX_COUNTED_IDS as u16 + 10 {
            c.add(PacketId::new(1000 + k, 7));
        }
        assert_eq!(c.map().len(), MAX_COUNTED_IDS);
        assert_eq!(c.other(), 12);
    }
}
