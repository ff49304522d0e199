//! The memory-bounded cache of grid responses and grid spectrograms.

use std::collections::HashMap;
use std::hash::Hash;
use std::mem::size_of;

use glam::Vec3;
use half::f16;

use super::{Arrival, BandValues, GridPoint, RoomResponse};

/// Bytes counted for each entry beyond its data: its key, bookkeeping and the hash table's share.
const ENTRY_OVERHEAD_BYTES: usize = 96;

/// A room response at a grid point: which scene (its index), which source (its position's bits)
/// and which point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct ResponseKey {
    pub scene: u32,
    pub source: [u32; 3],
    pub point: GridPoint,
}

impl ResponseKey {
    pub fn new(scene: usize, source: Vec3, point: GridPoint) -> Self {
        Self {
            scene: scene as u32,
            source: source.to_array().map(f32::to_bits),
            point,
        }
    }

    /// The source's position.
    pub fn source_position(&self) -> Vec3 {
        Vec3::from_array(self.source.map(f32::from_bits))
    }
}

/// The twelve-direction spectrograms of a grid point: its response, the sound and which of the
/// sound's windows the source plays, and the rounded heading (within one sub-view spacing) of
/// the first direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct SpectrogramKey {
    pub response: ResponseKey,
    pub sound: u16,
    pub segment: u32,
    pub heading: u32,
}

/// A cached value, its size and the batch that last used it.
struct Entry<T> {
    value: T,
    bytes: usize,
    last_used: u64,
}

/// Which entry, for eviction.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum EntryKey {
    Response(ResponseKey),
    Spectrogram(SpectrogramKey),
}

/// Grid responses and grid spectrograms under one memory bound, evicted least recently used
/// first. Entries are used in batches (one batch of observations); those of the current batch
/// are never evicted.
pub(crate) struct ObservationCache {
    bound_bytes: usize,
    used_bytes: usize,
    batch: u64,
    /// The entries older than batch `eviction_order_batch` when it first had to evict, most
    /// recently used first, so that the least recently used is popped from the end: one sort
    /// serves every eviction of a batch. An entry used again since is skipped when popped.
    eviction_order: Vec<(u64, EntryKey)>,
    /// The batch `eviction_order` was sorted in; 0, before the first batch, when none was.
    eviction_order_batch: u64,
    responses: HashMap<ResponseKey, Entry<RoomResponse>>,
    /// Stored at half precision (a relative rounding of at most 2⁻¹¹), halving the memory of
    /// the entries that dominate the cache.
    spectrograms: HashMap<SpectrogramKey, Entry<Vec<f16>>>,
}

impl ObservationCache {
    pub fn new(bound_bytes: usize) -> Self {
        Self {
            bound_bytes,
            used_bytes: 0,
            batch: 0,
            eviction_order: Vec::new(),
            eviction_order_batch: 0,
            responses: HashMap::new(),
            spectrograms: HashMap::new(),
        }
    }

    /// Starts a new batch of uses.
    pub fn start_batch(&mut self) {
        self.batch += 1;
    }

    /// Bytes the entries hold.
    pub fn used_bytes(&self) -> usize {
        self.used_bytes
    }

    /// The numbers of cached responses and spectrograms.
    pub fn entry_counts(&self) -> (usize, usize) {
        (self.responses.len(), self.spectrograms.len())
    }

    /// Marks the response as used by this batch; whether it is cached.
    pub fn touch_response(&mut self, key: &ResponseKey) -> bool {
        touch(&mut self.responses, key, self.batch)
    }

    /// Marks the spectrograms as used by this batch; whether they are cached.
    pub fn touch_spectrogram(&mut self, key: &SpectrogramKey) -> bool {
        touch(&mut self.spectrograms, key, self.batch)
    }

    pub fn response(&self, key: &ResponseKey) -> Option<&RoomResponse> {
        self.responses.get(key).map(|entry| &entry.value)
    }

    pub fn spectrogram(&self, key: &SpectrogramKey) -> Option<&[f16]> {
        self.spectrograms
            .get(key)
            .map(|entry| entry.value.as_slice())
    }

    /// Bytes counted for caching `response`.
    pub fn response_bytes(response: &RoomResponse) -> usize {
        size_of::<RoomResponse>()
            + response.arrivals.capacity() * size_of::<Arrival>()
            + response.tail.band_energy.capacity() * size_of::<BandValues>()
            + ENTRY_OVERHEAD_BYTES
    }

    /// Bytes counted for caching spectrograms of `values` half-precision values.
    pub fn spectrogram_bytes(values: usize) -> usize {
        values * size_of::<f16>() + ENTRY_OVERHEAD_BYTES
    }

    /// Caches `response`; make room for it first ([`Self::make_room`]).
    pub fn insert_response(&mut self, key: ResponseKey, response: RoomResponse) {
        let bytes = Self::response_bytes(&response);
        self.used_bytes += insert(&mut self.responses, key, response, bytes, self.batch);
    }

    /// Caches `spectrograms`, at half precision; make room for them first ([`Self::make_room`]).
    pub fn insert_spectrogram(&mut self, key: SpectrogramKey, spectrograms: Vec<f16>) {
        let bytes = Self::spectrogram_bytes(spectrograms.capacity());
        self.used_bytes += insert(&mut self.spectrograms, key, spectrograms, bytes, self.batch);
    }

    /// Evicts entries not used by the current batch, least recently used first, until
    /// `incoming_bytes` more fit the bound (or only the current batch's entries remain), and
    /// gives back the evicted spectrograms' buffers for the new entries to reuse: a cache at
    /// its bound then holds its memory instead of freeing and allocating it again every batch.
    /// A batch may make room several times, as it computes its entries part by part.
    pub fn make_room(&mut self, incoming_bytes: usize) -> Vec<Vec<f16>> {
        let mut spare_buffers = Vec::new();
        let batch = self.batch;
        if self.used_bytes + incoming_bytes <= self.bound_bytes {
            return spare_buffers;
        }
        if self.eviction_order_batch != batch {
            self.sort_eviction_order();
        }
        while self.used_bytes + incoming_bytes > self.bound_bytes {
            let Some((_, key)) = self.eviction_order.pop() else {
                break;
            };
            // An entry used by this batch after the sort stays, and so does one evicted already.
            let freed = match key {
                EntryKey::Response(key) => {
                    remove_older(&mut self.responses, &key, batch).map(|entry| entry.bytes)
                }
                EntryKey::Spectrogram(key) => remove_older(&mut self.spectrograms, &key, batch)
                    .map(|entry| {
                        spare_buffers.push(entry.value);
                        entry.bytes
                    }),
            };
            self.used_bytes -= freed.unwrap_or(0);
        }
        spare_buffers
    }

    /// Sorts the entries older than the current batch into [`Self::eviction_order`].
    fn sort_eviction_order(&mut self) {
        let batch = self.batch;
        let older = |last_used: u64| last_used < batch;
        self.eviction_order.clear();
        self.eviction_order.extend(
            self.responses
                .iter()
                .filter(|(_, entry)| older(entry.last_used))
                .map(|(key, entry)| (entry.last_used, EntryKey::Response(*key)))
                .chain(
                    self.spectrograms
                        .iter()
                        .filter(|(_, entry)| older(entry.last_used))
                        .map(|(key, entry)| (entry.last_used, EntryKey::Spectrogram(*key))),
                ),
        );
        self.eviction_order
            .sort_unstable_by(|first, second| second.cmp(first));
        self.eviction_order_batch = batch;
    }

    /// Drops every entry.
    pub fn clear(&mut self) {
        self.eviction_order.clear();
        self.responses.clear();
        self.spectrograms.clear();
        self.used_bytes = 0;
    }
}

fn touch<K: Eq + Hash, T>(map: &mut HashMap<K, Entry<T>>, key: &K, batch: u64) -> bool {
    map.get_mut(key)
        .map(|entry| entry.last_used = batch)
        .is_some()
}

/// Removes the entry of `key` when it is cached and was last used before `batch`.
fn remove_older<K: Eq + Hash, T>(
    map: &mut HashMap<K, Entry<T>>,
    key: &K,
    batch: u64,
) -> Option<Entry<T>> {
    if map.get(key)?.last_used < batch {
        map.remove(key)
    } else {
        None
    }
}

/// Inserts an entry of `bytes` (its overhead included) and gives the growth of the used bytes.
fn insert<K: Eq + Hash, T>(
    map: &mut HashMap<K, Entry<T>>,
    key: K,
    value: T,
    bytes: usize,
    batch: u64,
) -> usize {
    let entry = Entry {
        value,
        bytes,
        last_used: batch,
    };
    assert!(
        map.insert(key, entry).is_none(),
        "an entry is computed once"
    );
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(x: i32) -> SpectrogramKey {
        SpectrogramKey {
            response: ResponseKey::new(0, Vec3::ZERO, GridPoint { x, z: 0 }),
            sound: 0,
            segment: 0,
            heading: 0,
        }
    }

    /// Makes room for one entry of `values` and caches it, in a buffer the eviction gave back
    /// when there is one.
    fn insert(cache: &mut ObservationCache, x: i32, values: usize) {
        let spare = cache.make_room(ObservationCache::spectrogram_bytes(values));
        let buffer = spare
            .into_iter()
            .next()
            .unwrap_or_else(|| vec![f16::from_f32(x as f32); values]);
        cache.insert_spectrogram(key(x), buffer);
    }

    #[test]
    fn the_least_recently_used_entries_make_room_and_the_current_batch_stays() {
        let values = 1000;
        let entry_bytes = ObservationCache::spectrogram_bytes(values);
        let mut cache = ObservationCache::new(3 * entry_bytes);
        for x in 0..3 {
            cache.start_batch();
            insert(&mut cache, x, values);
        }
        assert_eq!(cache.used_bytes(), 3 * entry_bytes);
        // Entry 0 is used again, so entry 1 is now the least recently used: it makes room,
        // and its buffer comes back for reuse.
        cache.start_batch();
        assert!(cache.touch_spectrogram(&key(0)));
        let spare = cache.make_room(entry_bytes);
        assert!(cache.spectrogram(&key(1)).is_none());
        assert_eq!(spare.len(), 1);
        assert_eq!(spare[0][0].to_f32(), 1.0);
        assert!(cache.spectrogram(&key(0)).is_some() && cache.spectrogram(&key(2)).is_some());
        assert_eq!(cache.used_bytes(), 2 * entry_bytes);
        // Room that is already there evicts nothing.
        assert!(cache.make_room(entry_bytes).is_empty());
        assert_eq!(cache.entry_counts(), (0, 2));
        // A batch larger than the bound keeps its own entries.
        cache.start_batch();
        for x in 10..15 {
            insert(&mut cache, x, values);
        }
        assert_eq!(cache.entry_counts(), (0, 5));
        assert_eq!(cache.used_bytes(), 5 * entry_bytes);
    }

    #[test]
    fn a_batch_that_makes_room_twice_keeps_what_it_used_between() {
        let values = 1000;
        let entry_bytes = ObservationCache::spectrogram_bytes(values);
        let mut cache = ObservationCache::new(4 * entry_bytes);
        for x in 0..4 {
            cache.start_batch();
            insert(&mut cache, x, values);
        }
        // The first room evicts entry 0, the least recently used. Entry 1, next in line, is then
        // used by the same batch, so the second room passes over it and evicts entry 2.
        cache.start_batch();
        insert(&mut cache, 10, values);
        assert!(cache.spectrogram(&key(0)).is_none());
        assert!(cache.touch_spectrogram(&key(1)));
        insert(&mut cache, 11, values);
        assert!(cache.spectrogram(&key(1)).is_some());
        assert!(cache.spectrogram(&key(2)).is_none());
        assert!(cache.spectrogram(&key(3)).is_some());
        assert_eq!(cache.used_bytes(), 4 * entry_bytes);
        // The next batch sorts again: entry 3 is now the least recently used.
        cache.start_batch();
        insert(&mut cache, 12, values);
        assert!(cache.spectrogram(&key(3)).is_none());
        assert_eq!(cache.entry_counts(), (0, 4));
    }
}
