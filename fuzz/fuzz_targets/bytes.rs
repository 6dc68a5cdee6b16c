//! Reading structured values out of the fuzzer's bytes (zeros once they run out).
#![allow(dead_code)]

pub struct Bytes<'a>(pub &'a [u8]);

impl Bytes<'_> {
    pub fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    /// In `[lo, hi]`.
    pub fn unit(&mut self, lo: f64, hi: f64) -> f64 {
        let v = u16::from_le_bytes([self.u8(), self.u8()]) as f64 / 65535.0;
        lo + (hi - lo) * v
    }
    /// Occasionally a non-finite or extreme value, so bad input is exercised too.
    pub fn wild(&mut self, lo: f64, hi: f64) -> f64 {
        match self.u8() {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => -1.0,
            3 => 0.0,
            _ => self.unit(lo, hi),
        }
    }
}
