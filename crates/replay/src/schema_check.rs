//! Checking a `ros2msg` schema text a file carries against the definition
//! the decoder implements: the CDR layout follows from the fields, so a
//! file whose schema differs (a `float64[10]` covariance, an unbounded
//! array, a reordered field) is refused by name rather than decoded with a
//! fixed layout.
//!
//! Two texts agree when every message definition the expected text holds
//! (the top-level one and each `MSG: pkg/Type` dependency) appears in the
//! file's text with the same fields in the same order. Comments, blank
//! lines, constants and default values do not change the layout and are
//! ignored; `pkg/msg/Type` and `pkg/Type` name the same type.

use std::collections::HashMap;

/// One field: its type (normalised) and name.
type Field = (String, String);

/// The message definitions of a schema text: `""` for the top-level one,
/// `pkg/Type` for each dependency.
fn definitions(text: &str) -> HashMap<String, Vec<Field>> {
    let mut defs: HashMap<String, Vec<Field>> = HashMap::new();
    let mut current = String::new();
    defs.insert(current.clone(), Vec::new());
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() || line.chars().all(|c| c == '=') {
            continue;
        }
        if let Some(name) = line.strip_prefix("MSG:") {
            current = normalise_type(name.trim());
            defs.entry(current.clone()).or_default();
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(ty), Some(name)) = (words.next(), words.next()) else {
            // A lone word: not a field; keep it so that it fails to match.
            defs.entry(current.clone()).or_default().push((line.to_owned(), String::new()));
            continue;
        };
        // A constant (`uint8 FOO=1` or `uint8 FOO = 1`) takes no bytes.
        if name.contains('=') || words.next().is_some_and(|w| w.starts_with('=')) {
            continue;
        }
        defs.entry(current.clone()).or_default().push((normalise_type(ty), name.to_owned()));
    }
    defs
}

/// `pkg/msg/Type` → `pkg/Type`; a bare `Header` is `std_msgs/Header`.
fn normalise_type(ty: &str) -> String {
    let (base, array) = match ty.find('[') {
        Some(i) => ty.split_at(i),
        None => (ty, ""),
    };
    let base = match base.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, "msg", name] => format!("{pkg}/{name}"),
        ["Header"] => "std_msgs/Header".to_owned(),
        _ => base.to_owned(),
    };
    format!("{base}{array}")
}

/// `None` if `actual` defines every message of `expected` with the same
/// fields; else what differs, for the error message.
pub(crate) fn schema_mismatch(actual: &str, expected: &str) -> Option<String> {
    let got = definitions(actual);
    let want = definitions(expected);
    let mut names: Vec<&String> = want.keys().collect();
    names.sort();
    for name in names {
        let label = if name.is_empty() { "the message".to_owned() } else { name.clone() };
        let fields = &want[name];
        let Some(have) = got.get(name) else {
            return Some(format!("its schema text lacks the definition of {label}"));
        };
        if have != fields {
            let show = |f: &[Field]| f.iter().map(|(t, n)| format!("{t} {n}")).collect::<Vec<_>>().join("; ");
            let first = fields.iter().zip(have).position(|(a, b)| a != b).unwrap_or(fields.len().min(have.len()));
            let detail = match (fields.get(first), have.get(first)) {
                (Some((wt, wn)), Some((ht, hn))) => format!("field {} is `{ht} {hn}`, expected `{wt} {wn}`", first + 1),
                (Some((wt, wn)), None) => format!("it ends before field {} `{wt} {wn}`", first + 1),
                (None, Some((ht, hn))) => format!("it has an extra field `{ht} {hn}`"),
                (None, None) => show(have),
            };
            return Some(format!("its schema text defines {label} differently: {detail}"));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::{AccelerometerArray, Imu, RosMessage};

    #[test]
    fn own_schemas_agree_with_themselves_and_with_a_commented_ros_text() {
        assert_eq!(schema_mismatch(Imu::SCHEMA, Imu::SCHEMA), None);
        assert_eq!(schema_mismatch(AccelerometerArray::SCHEMA, AccelerometerArray::SCHEMA), None);
        // What rosbag2 writes: comments, `msg/` paths, a bare Header.
        let commented = Imu::SCHEMA
            .replace("std_msgs/Header header", "# the header\nHeader header  # stamped\n")
            .replace("MSG: std_msgs/Header", "MSG: std_msgs/msg/Header\n# Standard metadata\nuint8 UNUSED_CONST=3");
        assert_eq!(schema_mismatch(&commented, Imu::SCHEMA), None, "{commented}");
    }

    #[test]
    fn regress_a_longer_or_unbounded_covariance_is_refused() {
        for bad in ["float64[10] orientation_covariance", "float64[] orientation_covariance"] {
            let text = Imu::SCHEMA.replace("float64[9] orientation_covariance", bad);
            assert_ne!(text, Imu::SCHEMA, "the replacement must hit");
            let msg = schema_mismatch(&text, Imu::SCHEMA).expect("refused");
            assert!(msg.contains("orientation_covariance") && msg.contains(bad.split(' ').next().unwrap()), "{msg}");
        }
        let reordered = Imu::SCHEMA.replace(
            "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y",
            "MSG: geometry_msgs/Vector3\nfloat64 y\nfloat64 x",
        );
        assert!(schema_mismatch(&reordered, Imu::SCHEMA).unwrap().contains("geometry_msgs/Vector3"));
        let top_only = Imu::SCHEMA.split(crate::ros2::SCHEMA_SEPARATOR).next().unwrap();
        assert!(schema_mismatch(top_only, Imu::SCHEMA).unwrap().contains("lacks"));
    }
}
