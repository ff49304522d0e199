//! Seeded byte mutations of files: bit flips, interesting bytes and integers, inserted,
//! deleted and duplicated ranges, truncation, splicing with another input and, for text
//! formats, dictionary tokens.

use rand::{Rng, RngExt};
use rand_pcg::Pcg64Mcg;

/// Bytes that often sit on a boundary a parser checks.
const INTERESTING_BYTES: [u8; 8] = [0x00, 0x01, 0x7f, 0x80, 0xff, 0x20, 0x0a, 0x22];

/// Integers that often break length or count arithmetic: zero, −1, the signed and unsigned
/// maxima, 2³¹ and lengths far beyond any file.
const INTERESTING_INTEGERS: [u64; 12] = [
    0,
    1,
    u64::MAX,
    i32::MAX as u64,
    1 << 31,
    u32::MAX as u64,
    1 << 32,
    i64::MAX as u64,
    1 << 40,
    1 << 60,
    0x7fff,
    0x8000,
];

/// What text formats get inserted: non-finite and out-of-range numbers, negative zero, the
/// characters that open and close strings, arrays, tables and lines, invalid UTF-8 and numbers
/// too large for any integer type.
const TEXT_TOKENS: [&[u8]; 24] = [
    b"nan",
    b"inf",
    b"-inf",
    b"+inf",
    b"NaN",
    b"Infinity",
    b"1e999",
    b"-1e999",
    b"-0",
    b"-1",
    b"0",
    b"4294967296",
    b"18446744073709551616",
    b"9223372036854775807",
    b"\"",
    b"[",
    b"]",
    b"{",
    b"}",
    b"=",
    b"\n",
    b"\xff\xfe",
    b"\xc3\x28",
    b"null",
];

/// One way of changing an input.
#[derive(Clone, Copy, Debug)]
enum Mutation {
    FlipBit,
    InterestingByte,
    InterestingInteger,
    InsertRandomBytes,
    DeleteRange,
    DuplicateRange,
    Truncate,
    Splice,
    InsertToken,
    ReplaceNumber,
    LongString,
}

const BINARY_MUTATIONS: [Mutation; 8] = [
    Mutation::FlipBit,
    Mutation::InterestingByte,
    Mutation::InterestingInteger,
    Mutation::InsertRandomBytes,
    Mutation::DeleteRange,
    Mutation::DuplicateRange,
    Mutation::Truncate,
    Mutation::Splice,
];

const TEXT_MUTATIONS: [Mutation; 11] = [
    Mutation::FlipBit,
    Mutation::InterestingByte,
    Mutation::InterestingInteger,
    Mutation::InsertRandomBytes,
    Mutation::DeleteRange,
    Mutation::DuplicateRange,
    Mutation::Truncate,
    Mutation::Splice,
    Mutation::InsertToken,
    Mutation::ReplaceNumber,
    Mutation::LongString,
];

/// The most mutations stacked on one input.
const MAX_STACKED: usize = 8;

/// Mutates inputs with every random choice drawn from its own seeded stream.
pub struct Mutator {
    rng: Pcg64Mcg,
    /// Inputs never grow beyond this many bytes.
    max_length: usize,
}

impl Mutator {
    pub fn new(rng: Pcg64Mcg, max_length: usize) -> Self {
        Self { rng, max_length }
    }

    /// The random stream, for choices the caller makes (which input, which part).
    pub fn rng(&mut self) -> &mut Pcg64Mcg {
        &mut self.rng
    }

    /// Applies 1 to 8 mutations to `data`; `text` adds the dictionary tokens; `other` is the
    /// input spliced in by a splice.
    pub fn mutate(&mut self, data: &mut Vec<u8>, text: bool, other: &[u8]) {
        let mutations: &[Mutation] = if text {
            &TEXT_MUTATIONS
        } else {
            &BINARY_MUTATIONS
        };
        let count = self.rng.random_range(1..=MAX_STACKED);
        for _ in 0..count {
            let mutation = mutations[self.rng.random_range(0..mutations.len())];
            self.apply(mutation, data, other);
        }
        data.truncate(self.max_length);
    }

    /// A position in `0..=length`.
    fn position(&mut self, length: usize) -> usize {
        self.rng.random_range(0..=length)
    }

    /// A range length, mostly short, sometimes up to a quarter of the input.
    fn range_length(&mut self, length: usize) -> usize {
        if self.rng.random_bool(0.8) {
            self.rng.random_range(1..=16)
        } else {
            self.rng.random_range(1..=(length / 4).max(1))
        }
    }

    fn apply(&mut self, mutation: Mutation, data: &mut Vec<u8>, other: &[u8]) {
        let length = data.len();
        match mutation {
            Mutation::FlipBit if length > 0 => {
                let index = self.rng.random_range(0..length);
                data[index] ^= 1 << self.rng.random_range(0..8);
            }
            Mutation::InterestingByte if length > 0 => {
                let index = self.rng.random_range(0..length);
                data[index] = INTERESTING_BYTES[self.rng.random_range(0..INTERESTING_BYTES.len())];
            }
            Mutation::InterestingInteger => {
                let value =
                    INTERESTING_INTEGERS[self.rng.random_range(0..INTERESTING_INTEGERS.len())];
                let width = [1, 2, 4, 8][self.rng.random_range(0..4)];
                // The value's low `width` bytes, little-endian mostly, sometimes big-endian.
                let bytes = if self.rng.random_bool(0.75) {
                    value.to_le_bytes()[..width].to_vec()
                } else {
                    value.to_be_bytes()[8 - width..].to_vec()
                };
                let index = self.position(length.saturating_sub(width));
                let end = (index + width).min(length);
                data.splice(index..end, bytes);
            }
            Mutation::InsertRandomBytes => {
                let count = self.range_length(length);
                let index = self.position(length);
                let repeated = self.rng.random_bool(0.5);
                let byte: u8 = self.rng.random();
                let inserted: Vec<u8> = (0..count)
                    .map(|_| if repeated { byte } else { self.rng.random() })
                    .collect();
                data.splice(index..index, inserted);
            }
            Mutation::DeleteRange if length > 0 => {
                let start = self.rng.random_range(0..length);
                let end = (start + self.range_length(length)).min(length);
                data.drain(start..end);
            }
            Mutation::DuplicateRange if length > 0 => {
                let start = self.rng.random_range(0..length);
                let end = (start + self.range_length(length)).min(length);
                let copy = data[start..end].to_vec();
                let index = self.position(length);
                data.splice(index..index, copy);
            }
            Mutation::Truncate => {
                let keep = self.position(length);
                data.truncate(keep);
            }
            Mutation::Splice if !other.is_empty() => {
                let cut = self.position(length);
                let from = self.rng.random_range(0..other.len());
                data.truncate(cut);
                data.extend_from_slice(&other[from..]);
            }
            Mutation::InsertToken => {
                let token = TEXT_TOKENS[self.rng.random_range(0..TEXT_TOKENS.len())];
                let index = self.position(length);
                data.splice(index..index, token.iter().copied());
            }
            Mutation::ReplaceNumber => self.replace_number(data),
            Mutation::LongString => {
                let count = self.rng.random_range(256..=8192);
                let index = self.position(length);
                let byte = if self.rng.random_bool(0.5) {
                    b'a'
                } else {
                    b'9'
                };
                data.splice(index..index, std::iter::repeat_n(byte, count));
            }
            // A mutation that needs bytes the input does not have changes nothing.
            _ => {}
        }
    }

    /// Replaces the number nearest after a random position (or the first, past the last) with
    /// a dictionary token, so that numeric fields receive `nan`, `inf`, `-0`, huge and negative
    /// values.
    fn replace_number(&mut self, data: &mut Vec<u8>) {
        // The first digit at or after a random position, wrapping around to the start.
        let start = self.position(data.len());
        let Some(mut first) = data[start..]
            .iter()
            .position(u8::is_ascii_digit)
            .map(|offset| start + offset)
            .or_else(|| data.iter().position(u8::is_ascii_digit))
        else {
            return;
        };
        while first > 0 && is_number_byte(data[first - 1]) {
            first -= 1;
        }
        let mut end = first;
        while end < data.len() && is_number_byte(data[end]) {
            end += 1;
        }
        let token = TEXT_TOKENS[self.rng.random_range(0..14)];
        data.splice(first..end, token.iter().copied());
    }

    /// A random 64-bit value from the mutator's stream.
    pub fn next_u64(&mut self) -> u64 {
        self.rng.next_u64()
    }
}

fn is_number_byte(byte: u8) -> bool {
    byte.is_ascii_digit() || matches!(byte, b'.' | b'-' | b'+' | b'e' | b'E' | b'_')
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_same_seed_makes_the_same_mutants() {
        let seed = b"name = \"x\"\n[run]\nparallel_episodes = 4\n".to_vec();
        let mutants = |stream: u64| {
            let mut mutator = Mutator::new(Pcg64Mcg::seed_from_u64(stream), 1 << 16);
            (0..50)
                .map(|_| {
                    let mut data = seed.clone();
                    mutator.mutate(&mut data, true, b"other = 1\n");
                    data
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(mutants(3), mutants(3));
        assert_ne!(mutants(3), mutants(4));
        assert!(mutants(3).iter().any(|mutant| *mutant != seed));
    }

    #[test]
    fn replacing_a_number_puts_a_token_where_the_number_was() {
        let mut mutator = Mutator::new(Pcg64Mcg::seed_from_u64(1), 1 << 16);
        for _ in 0..20 {
            let mut data = b"x = 12.5e3\n".to_vec();
            mutator.replace_number(&mut data);
            let text = String::from_utf8_lossy(&data).into_owned();
            assert!(text.starts_with("x = ") && text.ends_with('\n'), "{text}");
            assert!(!text.contains("12.5e3"), "{text}");
        }
    }

    #[test]
    fn inputs_never_grow_past_the_bound() {
        let mut mutator = Mutator::new(Pcg64Mcg::seed_from_u64(9), 100);
        for _ in 0..200 {
            let mut data = vec![b'7'; 90];
            mutator.mutate(&mut data, true, &[b'1'; 90]);
            assert!(data.len() <= 100);
        }
    }
}
