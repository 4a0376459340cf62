//! Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999): a frame of
//! `n` bytes becomes at most `n + ⌈n/254⌉ + 1` bytes without zeros, so a
//! single `0x00` delimits frames on the wire and a receiver resynchronises
//! at the next zero after any corruption.

/// Largest encoded size of `n` bytes (without the delimiter).
pub const fn max_encoded_len(n: usize) -> usize {
    n + n / 254 + 1
}

/// Encode `src` into `dst` (no delimiter); returns the encoded length, or
/// `None` when `dst` is too small.
pub fn encode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    if dst.len() < max_encoded_len(src.len()) {
        return None;
    }
    let mut code_at = 0;
    let mut out = 1;
    let mut code: u8 = 1;
    for &b in src {
        if b == 0 {
            dst[code_at] = code;
            code_at = out;
            out += 1;
            code = 1;
        } else {
            dst[out] = b;
            out += 1;
            code += 1;
            if code == 0xFF {
                dst[code_at] = code;
                code_at = out;
                out += 1;
                code = 1;
            }
        }
    }
    dst[code_at] = code;
    Some(out)
}

/// Decode one COBS block (without its delimiter) into `dst`; `None` on a
/// malformed block (a zero inside, a code past the end) or a short `dst`.
pub fn decode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    let mut i = 0;
    let mut out = 0;
    while i < src.len() {
        let code = src[i] as usize;
        if code == 0 || i + code > src.len() {
            return None;
        }
        i += 1;
        for _ in 1..code {
            if src[i] == 0 || out >= dst.len() {
                return None;
            }
            dst[out] = src[i];
            out += 1;
            i += 1;
        }
        if code < 0xFF && i < src.len() {
            if out >= dst.len() {
                return None;
            }
            dst[out] = 0;
            out += 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_vectors() {
        // From the COBS paper / Wikipedia examples.
        let cases: [(&[u8], &[u8]); 4] = [
            (&[0x00], &[0x01, 0x01]),
            (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
            (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
            (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
        ];
        for (raw, enc) in cases {
            let mut buf = [0u8; 16];
            let n = encode(raw, &mut buf).unwrap();
            assert_eq!(&buf[..n], enc);
            let mut back = [0u8; 16];
            let m = decode(enc, &mut back).unwrap();
            assert_eq!(&back[..m], raw);
        }
    }

    proptest! {
        #[test]
        fn round_trip_without_zeros(data in prop::collection::vec(any::<u8>(), 0..700)) {
            let mut enc = vec![0u8; max_encoded_len(data.len())];
            let n = encode(&data, &mut enc).unwrap();
            prop_assert!(!enc[..n].contains(&0));
            let mut dec = vec![0u8; data.len()];
            let m = decode(&enc[..n], &mut dec).unwrap();
            prop_assert_eq!(&dec[..m], &data[..]);
        }
    }
}
