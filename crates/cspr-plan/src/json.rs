//! Reading JSON documents strictly: a spec or plan file is UTF-8 text
//! (a byte-order mark is refused with the fix), a syntax error carries its
//! line and column, and a key given twice in one object is an error (serde's
//! default keeps the last silently; a spec with two `cycles` is a mistake).

use serde::Deserialize;
use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Number, Value};
use std::fmt;

/// Why a document could not be read as JSON (no JSON path yet: the
/// document is not a value at all).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JsonError {
    #[error(
        "the file starts with a UTF-8 byte-order mark (EF BB BF); save it as UTF-8 without BOM"
    )]
    ByteOrderMark,
    #[error(
        "not UTF-8 text: invalid byte 0x{byte:02X} at line {line}, column {column}; save the file as UTF-8"
    )]
    NotUtf8 {
        byte: u8,
        line: usize,
        column: usize,
    },
    #[error("invalid JSON at line {line}, column {column}: {message}")]
    Syntax {
        line: usize,
        column: usize,
        message: String,
    },
}

/// Parse the bytes of a JSON file strictly (see the module doc).
pub fn parse_bytes(bytes: &[u8]) -> Result<Value, JsonError> {
    if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
        return Err(JsonError::ByteOrderMark);
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let good = &bytes[..e.valid_up_to()];
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        let line_start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        // Columns count characters, as serde_json's do.
        let column = 1 + String::from_utf8_lossy(&good[line_start..]).chars().count();
        JsonError::NotUtf8 {
            byte: bytes[e.valid_up_to()],
            line,
            column,
        }
    })?;
    parse_str(text)
}

/// Parse JSON text strictly (duplicate keys refused, see the module doc).
pub fn parse_str(text: &str) -> Result<Value, JsonError> {
    if text.starts_with('\u{feff}') {
        return Err(JsonError::ByteOrderMark);
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let value = StrictValue
        .deserialize(&mut de)
        .and_then(|v| de.end().map(|()| v))
        .map_err(|e| JsonError::Syntax {
            line: e.line(),
            column: e.column(),
            message: strip_position(&e.to_string()),
        })?;
    Ok(value)
}

/// serde_json appends " at line L column C" to its messages; the error
/// carries them as fields.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

/// Builds a [`Value`] like serde_json's own, but refuses duplicate keys.
struct StrictValue;

impl<'de> DeserializeSeed<'de> for StrictValue {
    type Value = Value;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for StrictValue {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Value, E> {
        Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| E::custom(format!("the number {v} is not finite")))
    }
    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_owned()))
    }
    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_none<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_some<D: de::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut out = Vec::new();
        while let Some(v) = seq.next_element_seed(StrictValue)? {
            out.push(v);
        }
        Ok(Value::Array(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut out = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.contains_key(&key) {
                return Err(de::Error::custom(format!(
                    "the key `{key}` is given twice in one object; keep one of them"
                )));
            }
            let v = map.next_value_seed(StrictValue)?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }
}

/// `Deserialize` for callers that want a strict value inside other types.
impl<'de> Deserialize<'de> for Strict {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        StrictValue.deserialize(d).map(Strict)
    }
}

/// A JSON value read with duplicate keys refused.
#[derive(Debug, Clone, PartialEq)]
pub struct Strict(pub Value);

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn reads_what_serde_json_reads() {
        let text = r#"{"a": [1, -2, 3.5, true, null, "x"], "b": {"c": 1e3}}"#;
        let ours = parse_str(text).unwrap();
        let theirs: Value = serde_json::from_str(text).unwrap();
        assert_eq!(ours, theirs);
        // Key order is kept (preserve_order).
        let keys: Vec<_> = ours.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["a", "b"]);
    }

    #[test]
    fn duplicate_keys_are_named_with_their_position() {
        let e = parse_str("{\n  \"cycles\": 2,\n  \"cycles\": 3\n}").unwrap_err();
        let JsonError::Syntax {
            line, ref message, ..
        } = e
        else {
            panic!("{e:?}")
        };
        assert_eq!(line, 3);
        assert!(message.contains("`cycles` is given twice"), "{message}");
        // The same key in different objects is fine.
        assert_eq!(
            parse_str(r#"{"a": {"x": 1}, "b": {"x": 2}}"#).unwrap(),
            json!({"a": {"x": 1}, "b": {"x": 2}})
        );
    }

    #[test]
    fn bom_and_invalid_utf8_say_how_to_fix() {
        let e = parse_bytes(b"\xEF\xBB\xBF{}").unwrap_err();
        assert_eq!(e, JsonError::ByteOrderMark);
        assert!(e.to_string().contains("without BOM"));
        let e = parse_bytes(b"{\n  \"a\": \"caf\xE9\"\n}").unwrap_err();
        assert_eq!(
            e,
            JsonError::NotUtf8 {
                byte: 0xE9,
                line: 2,
                column: 12
            }
        );
    }

    #[test]
    fn syntax_errors_carry_line_and_column() {
        let e = parse_str("{\n  \"a\": 1,\n}").unwrap_err();
        assert!(matches!(e, JsonError::Syntax { line: 3, .. }), "{e:?}");
        assert!(parse_str("{} x").is_err(), "trailing characters");
    }
}
