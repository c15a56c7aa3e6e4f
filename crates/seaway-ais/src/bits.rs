//! AIVDM payload armouring: six-bit characters to a bit buffer, and big-endian bit fields.

/// A message body as bits, most significant first. Callers check [`BitBuf::len`] against what
/// their message type needs; reads past the end are cut short (see [`BitBuf::u`]).
#[derive(Debug, Default, Clone)]
pub struct BitBuf {
    bytes: Vec<u8>,
    nbits: usize,
}

impl BitBuf {
    pub fn clear(&mut self) {
        self.bytes.clear();
        self.nbits = 0;
    }

    /// Number of bits held.
    pub fn len(&self) -> usize {
        self.nbits
    }

    pub fn is_empty(&self) -> bool {
        self.nbits == 0
    }

    /// Appends armoured payload characters; `fill` bits are dropped from the end of this chunk.
    /// Returns false when a character is outside the armouring alphabet.
    pub fn push_armored(&mut self, payload: &[u8], fill: usize) -> bool {
        for &c in payload {
            let v = match c {
                b'0'..=b'W' => c - b'0',
                b'`'..=b'w' => c - b'0' - 8,
                _ => return false,
            };
            self.push6(v);
        }
        self.nbits = self.nbits.saturating_sub(fill.min(self.nbits));
        // Dropped fill bits may linger in the last byte: clear them so later pushes are exact.
        let full = self.nbits / 8;
        let rem = self.nbits % 8;
        self.bytes.truncate(full + usize::from(rem > 0));
        if rem > 0 {
            let last = self.bytes.len() - 1;
            self.bytes[last] &= 0xFFu8 << (8 - rem);
        }
        true
    }

    fn push6(&mut self, v: u8) {
        let off = self.nbits % 8;
        if off == 0 {
            self.bytes.push(v << 2);
        } else if off <= 2 {
            let last = self.bytes.len() - 1;
            self.bytes[last] |= v << (2 - off);
        } else {
            let last = self.bytes.len() - 1;
            self.bytes[last] |= v >> (off - 2);
            self.bytes.push(v << (10 - off));
        }
        self.nbits += 6;
    }

    /// Unsigned field of `len` ≤ 57 bits starting at bit `start`. A field cut short by the end
    /// of the message yields the bits that are there (gpsd does the same with short type 1s).
    #[inline]
    pub fn u(&self, start: usize, len: usize) -> u64 {
        debug_assert!(len <= 57);
        let len = len.min(self.nbits.saturating_sub(start));
        if len == 0 {
            return 0;
        }
        let first = start / 8;
        let mut word = [0u8; 8];
        let end = (first + 8).min(self.bytes.len());
        if first < end {
            word[..end - first].copy_from_slice(&self.bytes[first..end]);
        }
        let w = u64::from_be_bytes(word);
        let shift = 64 - (start % 8) - len;
        (w >> shift) & ((1u64 << len) - 1)
    }

    /// Two's-complement signed field.
    #[inline]
    pub fn i(&self, start: usize, len: usize) -> i64 {
        let len = len.min(self.nbits.saturating_sub(start));
        if len == 0 {
            return 0;
        }
        let v = self.u(start, len) as i64;
        let sign = 1i64 << (len - 1);
        (v ^ sign) - sign
    }

    #[inline]
    pub fn bool(&self, start: usize) -> bool {
        self.u(start, 1) == 1
    }

    /// Six-bit ASCII text of `chars` characters, cut at the first `@` and right-trimmed, the way
    /// gpsd reports it. Characters past the end of the message are left off.
    pub fn text(&self, start: usize, chars: usize) -> String {
        let mut s = String::with_capacity(chars);
        for k in 0..chars {
            let at = start + 6 * k;
            if at + 6 > self.nbits {
                break;
            }
            let v = self.u(at, 6) as u8;
            if v == 0 {
                break;
            }
            s.push(if v < 32 { (v + 64) as char } else { v as char });
        }
        let trimmed = s.trim_end().len();
        s.truncate(trimmed);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_type_and_mmsi_of_a_known_sentence() {
        // gpsd_sample: type 1 from 371798000.
        let mut b = BitBuf::default();
        assert!(b.push_armored(b"15RTgt0PAso;90TKcjM8h6g208CQ", 0));
        assert_eq!(b.len(), 168);
        assert_eq!(b.u(0, 6), 1);
        assert_eq!(b.u(8, 30), 371_798_000);
        assert_eq!(b.u(50, 10), 123);
        assert_eq!(b.i(61, 28), -74_037_230);
    }

    #[test]
    fn fill_bits_are_dropped_between_chunks() {
        let mut a = BitBuf::default();
        a.push_armored(b"wwww", 0);
        let mut b = BitBuf::default();
        b.push_armored(b"ww", 2);
        b.push_armored(b"ww", 0);
        assert_eq!(b.len(), 22);
        assert_eq!(b.u(0, 10), 0x3FF);
        assert_eq!(b.u(10, 12), 0xFFF);
        assert!(!a.push_armored(b"x", 0));
    }
}
