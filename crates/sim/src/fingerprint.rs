//! Fingerprints of results, exact to the last bit of every number: the bit-identity tests
//! keep one per trajectory and report the project makes for the shared clips and the demo,
//! so a change that was meant to move no number proves it.

use serde::Serialize;
use serde_json::Value;

/// Keys whose values are measurements of the run, not results: wall-clock speed, elapsed
/// time, and the output files' paths.
pub const NOT_RESULTS: [&str; 3] = ["realtime_factor", "seconds", "files"];

/// A 64-bit FNV-1a fingerprint of `x` as a JSON value (straight from the value, never
/// through text, whose parsing may move a float by an ulp): object keys are sorted, the keys
/// in [`NOT_RESULTS`] are left out, and every float counts by its bits. Equal fingerprints:
/// bit-identical results.
pub fn fingerprint<T: Serialize + ?Sized>(x: &T) -> u64 {
    fingerprint_json(&serde_json::to_value(x).expect("results serialise to JSON"))
}

/// [`fingerprint`] of a JSON value already read (a `report.json`, a `trajectory.json`).
pub fn fingerprint_json(v: &Value) -> u64 {
    let mut canon = String::new();
    canonical(v, &mut canon);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in canon.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn canonical(v: &Value, out: &mut String) {
    match v {
        Value::Object(m) => {
            let mut keys: Vec<&String> = m
                .keys()
                .filter(|k| !NOT_RESULTS.contains(&k.as_str()))
                .collect();
            keys.sort();
            out.push('{');
            for k in keys {
                out.push_str(k);
                out.push(':');
                canonical(&m[k], out);
                out.push(',');
            }
            out.push('}');
        }
        Value::Array(a) => {
            out.push('[');
            for x in a {
                canonical(x, out);
                out.push(',');
            }
            out.push(']');
        }
        Value::Number(n) => match n.as_f64() {
            Some(f) if n.is_f64() => out.push_str(&format!("f{:016x}", f.to_bits())),
            _ => out.push_str(&n.to_string()),
        },
        other => out.push_str(&other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_ulp_key_order_and_wall_clock() {
        let a = serde_json::json!({"x": 0.1, "y": [1, 2.5], "seconds": 3.0});
        let b = serde_json::json!({"y": [1, 2.5], "x": 0.1, "seconds": 9.0});
        assert_eq!(fingerprint_json(&a), fingerprint_json(&b));
        let c = serde_json::json!({"x": f64::from_bits(0.1f64.to_bits() + 1), "y": [1, 2.5]});
        assert_ne!(fingerprint_json(&a), fingerprint_json(&c));
        let d = serde_json::json!({"x": 0.1, "y": [2.5, 1]});
        assert_ne!(fingerprint_json(&a), fingerprint_json(&d));
        assert_eq!(
            fingerprint(&[0.1, 0.2]),
            fingerprint_json(&serde_json::json!([0.1, 0.2]))
        );
    }
}
