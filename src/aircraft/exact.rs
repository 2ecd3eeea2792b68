//! Fixed-length number arrays in TOML read exactly: serde's `[f64; N]`
//! takes the first N elements of a longer array and drops the rest
//! silently (`window = [1, 2, 3]` was read as `[1, 2]`); these refuse it
//! with the length found and the length wanted, as for a shorter one.
//! Use as `#[serde(deserialize_with = "exact::array")]`, or
//! `exact::option` (with `#[serde(default)]`) for an optional array.

use serde::de::{Deserialize, Deserializer, Error};

/// `[f64; N]`, exactly N numbers.
pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    let n = v.len();
    v.try_into()
        .map_err(|_| D::Error::invalid_length(n, &format!("an array of {N} numbers").as_str()))
}

/// `Option<[f64; N]>`, exactly N numbers where given.
pub fn option<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<[f64; N]>, D::Error> {
    #[derive(serde::Deserialize)]
    struct Exact<const M: usize>(#[serde(deserialize_with = "array")] [f64; M]);
    Ok(Option::<Exact<N>>::deserialize(d)?.map(|e| e.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    struct T {
        #[serde(deserialize_with = "array")]
        a: [f64; 3],
        #[serde(default, deserialize_with = "option")]
        b: Option<[f64; 2]>,
    }

    #[test]
    fn longer_and_shorter_arrays_are_refused_and_exact_ones_read() {
        let t: T = toml::from_str("a = [1, 2, 3]\nb = [4, 5]").unwrap();
        assert_eq!((t.a, t.b), ([1.0, 2.0, 3.0], Some([4.0, 5.0])));
        let t: T = toml::from_str("a = [1, 2, 3]").unwrap();
        assert_eq!(t.b, None);
        for (text, found) in [
            ("a = [1, 2, 3, 4]", "4"),
            ("a = [1, 2]", "2"),
            ("a = [1, 2, 3]\nb = [1, 2, 3]", "3"),
            ("a = [1, 2, 3]\nb = [1]", "1"),
        ] {
            let e = toml::from_str::<T>(text).unwrap_err().to_string();
            assert!(
                e.contains(&format!("invalid length {found}")),
                "{text}: {e}"
            );
            assert!(e.contains("numbers"), "{text}: {e}");
        }
    }
}
