//! Fast fixed-point number formatting for the TSV writers.

/// Appends `x` with `decimals` digits after the point (rounded half away from zero).
pub fn push_fixed(buf: &mut Vec<u8>, x: f64, decimals: u32) {
    let scale = 10i64.pow(decimals);
    let v = (x * scale as f64).round() as i64;
    if v < 0 {
        buf.push(b'-');
    }
    let a = v.unsigned_abs();
    push_uint(buf, a / scale as u64);
    if decimals > 0 {
        buf.push(b'.');
        let frac = a % scale as u64;
        let mut digits = [b'0'; 20];
        let mut f = frac;
        for i in (0..decimals as usize).rev() {
            digits[i] = b'0' + (f % 10) as u8;
            f /= 10;
        }
        buf.extend_from_slice(&digits[..decimals as usize]);
    }
}

/// Appends an unsigned integer.
pub fn push_uint(buf: &mut Vec<u8>, mut n: u64) {
    let mut tmp = [0u8; 20];
    let mut i = tmp.len();
    loop {
        i -= 1;
        tmp[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    buf.extend_from_slice(&tmp[i..]);
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn formats_like_printf() {
        for &(x, d, s) in &[
            (1.2345, 3, "1.235"),
            (-0.0004, 3, "0.000"),
            (-12.5, 1, "-12.5"),
            (1000.0, 3, "1000.000"),
            (-0.0006, 3, "-0.001"),
        ] {
            let mut b = Vec::new();
            push_fixed(&mut b, x, d);
            assert_eq!(String::from_utf8(b).unwrap(), s, "{x}");
        }
    }
}
