//! Protobuf encoding of hoopsim's own scalar topics, and the name rules that keep every
//! schema and message valid whatever a user names a probe or group.
//!
//! A scalar topic is one protobuf message type, described by a `FileDescriptorSet` stored
//! as the channel's schema (schema encoding "protobuf", as Foxglove and the official
//! `mcap-protobuf-support` readers expect):
//!
//! ```text
//! syntax = "proto3"; package hoopsim;
//! message <TypeName> { double t = 1; double <field_1> = 2; double <field_2> = 3; ... }
//! ```
//!
//! Every field is written on every message (a zero too, so a row never has a hole) in field
//! order: tag, then the 8 little-endian bytes of the `f64`. A non-finite value is stored as
//! it is (protobuf doubles carry NaN and infinities). Descriptions with units travel in the
//! channel's metadata map (field name -> "what [unit]"), since descriptors have no place
//! for them.
//!
//! Names: protobuf field names must be identifiers (`[A-Za-z_][A-Za-z0-9_]*`), so field
//! names are checked ([`check_field_name`]); a type name is derived from the topic by
//! [`type_name_of`], which replaces every other character, so a topic may hold quotes,
//! backslashes, control characters or non-ASCII letters and the schema stays valid (the
//! topic itself is stored unchanged: MCAP topics are UTF-8 strings).

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

/// Protobuf package of hoopsim's own message types.
pub const PACKAGE: &str = "hoopsim";

/// Name of the time field (field number 1) of every scalar message.
pub const TIME_FIELD: &str = "t";

/// Whether `name` is a protobuf identifier: `[A-Za-z_][A-Za-z0-9_]*`.
pub fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Refuses a field name that is not an identifier or is the time field; the reason names
/// the rule.
pub fn check_field_name(name: &str) -> Result<(), &'static str> {
    if name == TIME_FIELD {
        return Err("field names must not be \"t\" (the time field)");
    }
    if !is_identifier(name) {
        return Err(
            "field names must be identifiers: a letter or '_', then letters, digits or '_'",
        );
    }
    Ok(())
}

/// The message type name of a topic: every character that is not an ASCII letter, digit or
/// '_' becomes '_', runs of '_' from '/' are kept, leading/trailing '_' trimmed, and a
/// leading digit gets a 'T' in front. "/probe/mid \"x\"" gives "probe_mid__x_" trimmed to
/// "probe_mid__x"; an empty result is "topic".
pub fn type_name_of(topic: &str) -> String {
    let mapped: String = topic
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let trimmed = mapped.trim_matches('_');
    match trimmed.chars().next() {
        None => "topic".to_string(),
        Some(c) if c.is_ascii_digit() => format!("T{trimmed}"),
        Some(_) => trimmed.to_string(),
    }
}

/// The schema (a serialized `FileDescriptorSet`) of a scalar message type `type_name` with
/// `t` and `fields`, all `double`, numbered from 1 in that order.
pub fn scalar_descriptor(type_name: &str, fields: &[&str]) -> Vec<u8> {
    let field = |(i, name): (usize, &str)| FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(i as i32 + 1),
        label: Some(Label::Optional as i32),
        r#type: Some(Type::Double as i32),
        json_name: Some(name.to_string()),
        ..Default::default()
    };
    let message = DescriptorProto {
        name: Some(type_name.to_string()),
        field: std::iter::once(TIME_FIELD)
            .chain(fields.iter().copied())
            .enumerate()
            .map(field)
            .collect(),
        ..Default::default()
    };
    let file = FileDescriptorProto {
        name: Some(format!("{PACKAGE}/{type_name}.proto")),
        package: Some(PACKAGE.to_string()),
        message_type: vec![message],
        syntax: Some("proto3".to_string()),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// The field names (in field-number order, `t` first) of a scalar schema written by
/// [`scalar_descriptor`]; None if `schema` is not such a descriptor (one message of
/// doubles numbered 1..=n).
pub fn scalar_fields(schema: &[u8]) -> Option<Vec<String>> {
    let set = FileDescriptorSet::decode(schema).ok()?;
    let [file] = set.file.as_slice() else {
        return None;
    };
    let [message] = file.message_type.as_slice() else {
        return None;
    };
    let mut names = Vec::with_capacity(message.field.len());
    for (i, f) in message.field.iter().enumerate() {
        let double = f.r#type == Some(Type::Double as i32);
        if !double || f.number != Some(i as i32 + 1) {
            return None;
        }
        names.push(f.name.clone()?);
    }
    Some(names)
}

fn push_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

/// Appends the message `t`, `values[0]`, `values[1]`, ... (field numbers 1, 2, 3, ...).
pub fn encode_scalars(buf: &mut Vec<u8>, t: f64, values: &[f64]) {
    for (i, v) in std::iter::once(t).chain(values.iter().copied()).enumerate() {
        // Field number i + 1, wire type 1 (64-bit).
        push_varint(buf, ((i as u64 + 1) << 3) | 1);
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// Decodes a scalar message: the value of every field number 1..=n (0, the proto3 default,
/// where another writer omitted a field). None on malformed input.
pub fn decode_scalars(payload: &[u8], n: usize) -> Option<Vec<f64>> {
    let mut out = vec![0.0; n];
    let mut rest = payload;
    while !rest.is_empty() {
        let mut key = 0u64;
        let mut shift = 0;
        loop {
            let (&b, tail) = rest.split_first()?;
            rest = tail;
            key |= u64::from(b & 0x7f) << shift;
            if b < 0x80 {
                break;
            }
            shift += 7;
            if shift > 63 {
                return None;
            }
        }
        if key & 7 != 1 {
            return None;
        }
        let (bytes, tail) = rest.split_first_chunk::<8>()?;
        rest = tail;
        let number = (key >> 3) as usize;
        if let Some(slot) = number.checked_sub(1).and_then(|i| out.get_mut(i)) {
            *slot = f64::from_le_bytes(*bytes);
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_and_type_names() {
        assert!(is_identifier("cell_12") && is_identifier("_x") && is_identifier("T"));
        for bad in ["", "1a", "a b", "a\"", "a\\b", "é", "a\n", "a.b"] {
            assert!(!is_identifier(bad), "{bad:?}");
        }
        assert!(check_field_name("t").is_err());
        assert_eq!(type_name_of("/truss/theta"), "truss_theta");
        assert_eq!(type_name_of("/probe/mid \"x\""), "probe_mid__x");
        assert_eq!(type_name_of("/probe/\\\u{7}é"), "probe");
        assert_eq!(type_name_of("/9"), "T9");
        assert_eq!(type_name_of("//"), "topic");
        for topic in ["/a\"b", "/\u{0}", "/ü/ß", "/x\\y"] {
            assert!(is_identifier(&type_name_of(topic)), "{topic:?}");
        }
    }

    #[test]
    fn round_trip_of_values_and_descriptor() {
        let fields = ["a", "b", "c"];
        let schema = scalar_descriptor("energy", &fields);
        assert_eq!(
            scalar_fields(&schema).unwrap(),
            vec!["t".to_string(), "a".into(), "b".into(), "c".into()]
        );
        // 20 fields: tags beyond field 15 take two bytes.
        let values: Vec<f64> = (0..20)
            .map(|i| match i {
                0 => f64::NAN,
                1 => -0.0,
                2 => f64::INFINITY,
                3 => 5e-324,
                _ => 1.0 / (i as f64 - 3.5),
            })
            .collect();
        let mut buf = Vec::new();
        encode_scalars(&mut buf, 0.125, &values);
        assert_eq!(buf.len(), 15 * 9 + 6 * 10);
        let back = decode_scalars(&buf, 21).unwrap();
        assert_eq!(back[0], 0.125);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back[1..]), bits(&values));
        assert!(decode_scalars(&buf[..buf.len() - 1], 21).is_none());
        assert!(
            decode_scalars(&[0x0a, 0x00], 2).is_none(),
            "wire type 2 refused"
        );
    }
}
