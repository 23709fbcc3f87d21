//! Reading a recording back: the topics with their schemas and messages, and the metadata
//! records, for `hoopsim export` and `hoopsim plot`.
//!
//! A finished file and the file of a killed run read the same way: messages are taken in
//! file order by a linear reader that ignores a missing end magic and stops at the first
//! record cut off after the last flush.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use prost::Message as _;
use serde_json::Value;

/// One channel of a recording: its schema and every message, in file (= time) order.
#[derive(Clone, Debug, Default)]
pub struct TopicData {
    /// Schema name (e.g. "truss.theta").
    pub schema_name: String,
    /// Schema encoding ("protobuf", or "jsonschema" for `/events`).
    pub schema_encoding: String,
    /// The schema parsed as JSON, when its encoding is "jsonschema".
    pub schema: Option<Value>,
    /// Field names (`t` first) of a hoopsim scalar topic (protobuf, see `record::proto`).
    pub scalar_fields: Option<Vec<String>>,
    /// The channel's metadata: a scalar topic's field descriptions by field name.
    pub channel_metadata: BTreeMap<String, String>,
    /// Message encoding ("protobuf" or "json").
    pub message_encoding: String,
    /// (log_time \[ns\], payload) of every message.
    pub messages: Vec<(u64, Vec<u8>)>,
}

/// A recording read into memory.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// Topics by name.
    pub topics: BTreeMap<String, TopicData>,
    /// Metadata records by name ("hoopsim", "summary").
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Whether the file has a summary section (it was finished, not killed).
    pub finished: bool,
    /// Whether every message read without error (false for a file cut off mid-chunk).
    pub clean: bool,
}

/// A column of a flat topic: field name, description, and whether it holds numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Field name in the JSON message.
    pub name: String,
    /// Schema description (carries the unit in brackets).
    pub description: String,
    /// Unit taken from the trailing `[...]` of the description, if any.
    pub unit: Option<String>,
    /// The field is a number (else a string).
    pub numeric: bool,
}

/// Errors of reading a recording.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be read.
    #[error("cannot read {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not an MCAP file (or its header is damaged).
    #[error("{} is not a readable MCAP file", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The reader's error.
        #[source]
        source: mcap::McapError,
    },
}

impl ReadError {
    /// As the library's error: a file that cannot be read is an I/O failure (exit 1); a
    /// file that is not an MCAP recording is bad input naming the `recording` argument
    /// (exit 2), with the reader's cause.
    pub fn into_hoop(self) -> crate::error::HoopError {
        if let ReadError::Mcap { path, source } = &self {
            return crate::scenario::ScenarioError::new(
                "recording",
                format!(
                    "{} is not a hoopsim MCAP recording: {source}",
                    path.display()
                ),
            )
            .into();
        }
        let context = self.to_string();
        let source = match self {
            ReadError::Io { source, .. } => source,
            ReadError::Mcap { source, .. } => std::io::Error::other(source.to_string()),
        };
        crate::error::HoopError::Io { context, source }
    }
}

impl Recording {
    /// Reads `path`: all topics, messages and metadata records.
    pub fn open(path: &Path) -> Result<Recording, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes).map_err(|source| ReadError::Mcap {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Refuses what is not an MCAP file before reading it leniently: an empty file, random
    /// bytes or a TOML file would otherwise read as a recording with nothing in it.
    fn check_magic(bytes: &[u8]) -> Result<(), mcap::McapError> {
        if bytes.len() < mcap::MAGIC.len() || bytes[..mcap::MAGIC.len()] != *mcap::MAGIC {
            return Err(mcap::McapError::BadMagic);
        }
        Ok(())
    }

    /// Reads an MCAP file held in memory.
    pub fn from_bytes(bytes: &[u8]) -> Result<Recording, mcap::McapError> {
        Self::check_magic(bytes)?;
        let mut rec = Recording {
            finished: matches!(mcap::Summary::read(bytes), Ok(Some(_))),
            clean: true,
            ..Default::default()
        };
        let opts = mcap::read::Options::IgnoreEndMagic.into();
        // Metadata records sit outside chunks; a linear pass over the records finds them.
        for record in mcap::read::LinearReader::new_with_options(bytes, opts)? {
            match record {
                Ok(mcap::records::Record::Metadata(m)) => {
                    rec.metadata.insert(m.name, m.metadata);
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
        for message in mcap::MessageStream::new_with_options(bytes, opts)? {
            let Ok(message) = message else {
                rec.clean = false;
                break;
            };
            let channel = &message.channel;
            let topic = rec
                .topics
                .entry(channel.topic.clone())
                .or_insert_with(|| TopicData::of_channel(channel));
            topic
                .messages
                .push((message.log_time, message.data.into_owned()));
        }
        Ok(rec)
    }

    /// Topics with a flat row per message (the protobuf scalar topics, and JSON topics
    /// whose every property is a number or a string), with their columns in field order
    /// (`t` first for hoopsim topics).
    pub fn flat_topics(&self) -> Vec<(&str, &TopicData, Vec<Column>)> {
        self.topics
            .iter()
            .filter_map(|(name, data)| Some((name.as_str(), data, data.columns()?)))
            .collect()
    }

    /// The numeric series of `field` on `topic` as (t \[s\], value) pairs, value NaN where
    /// the message holds a non-finite value or none. None if the topic is absent.
    pub fn series(&self, topic: &str, field: &str) -> Option<Vec<(f64, f64)>> {
        let data = self.topics.get(topic)?;
        if let Some(names) = &data.scalar_fields {
            let k = names.iter().position(|n| n == field);
            return Some(
                data.messages
                    .iter()
                    .filter_map(|(_, payload)| {
                        let v = super::proto::decode_scalars(payload, names.len())?;
                        let value = k.map_or(f64::NAN, |k| v[k]);
                        Some((v[0], if value.is_finite() { value } else { f64::NAN }))
                    })
                    .collect(),
            );
        }
        Some(
            data.messages
                .iter()
                .filter_map(|(_, payload)| {
                    let v: Value = serde_json::from_slice(payload).ok()?;
                    let t = v.get("t")?.as_f64()?;
                    Some((t, v.get(field).and_then(Value::as_f64).unwrap_or(f64::NAN)))
                })
                .collect(),
        )
    }

    /// The numeric field names (field order, without `t`) of a scalar topic.
    pub fn fields(&self, topic: &str) -> Vec<String> {
        self.topics
            .get(topic)
            .and_then(TopicData::columns)
            .unwrap_or_default()
            .into_iter()
            .filter(|c| c.numeric && c.name != "t")
            .map(|c| c.name)
            .collect()
    }

    /// The description (with unit) of `field` on `topic`, if recorded.
    pub fn description(&self, topic: &str, field: &str) -> Option<String> {
        let columns = self.topics.get(topic)?.columns()?;
        let column = columns.into_iter().find(|c| c.name == field)?;
        Some(column.description)
    }
}

impl TopicData {
    /// The schema and encodings of `channel`, with no messages yet.
    pub fn of_channel(channel: &mcap::Channel) -> TopicData {
        let (name, encoding, schema, scalar_fields) = match &channel.schema {
            Some(s) => (
                s.name.clone(),
                s.encoding.clone(),
                (s.encoding == "jsonschema")
                    .then(|| serde_json::from_slice(&s.data).ok())
                    .flatten(),
                (s.encoding == "protobuf" && s.name.starts_with("hoopsim."))
                    .then(|| super::proto::scalar_fields(&s.data))
                    .flatten(),
            ),
            None => Default::default(),
        };
        TopicData {
            schema_name: name,
            schema_encoding: encoding,
            schema,
            scalar_fields,
            channel_metadata: channel.metadata.clone(),
            message_encoding: channel.message_encoding.clone(),
            messages: Vec::new(),
        }
    }

    /// The columns of a flat topic (see [`Recording::flat_topics`]), None for the others.
    pub fn columns(&self) -> Option<Vec<Column>> {
        if let Some(names) = &self.scalar_fields {
            return Some(
                names
                    .iter()
                    .map(|name| {
                        let description =
                            self.channel_metadata.get(name).cloned().unwrap_or_default();
                        Column {
                            name: name.clone(),
                            unit: unit_of(&description),
                            description,
                            numeric: true,
                        }
                    })
                    .collect(),
            );
        }
        if self.message_encoding != "json" {
            return None;
        }
        flat_columns(self.schema.as_ref()?)
    }

    /// One message as JSON, whatever its encoding: a scalar message as
    /// `{"t": .., field: .., ...}` (a non-finite value as null), a Foxglove message
    /// (foxglove.SceneUpdate, foxglove.Log, foxglove.PointCloud) in the field names of
    /// its schema, a JSON message as it is. None if it does not decode.
    pub fn decode(&self, payload: &[u8]) -> Option<Value> {
        if let Some(names) = &self.scalar_fields {
            let values = super::proto::decode_scalars(payload, names.len())?;
            let object = names
                .iter()
                .zip(values)
                .map(|(n, v)| (n.clone(), Value::from(v)))
                .collect();
            return Some(Value::Object(object));
        }
        if self.message_encoding == "json" {
            return serde_json::from_slice(payload).ok();
        }
        use foxglove::messages::{Log, PointCloud, SceneUpdate};
        match self.schema_name.as_str() {
            "foxglove.SceneUpdate" => to_json(SceneUpdate::decode(payload).ok()?),
            "foxglove.Log" => to_json(Log::decode(payload).ok()?),
            "foxglove.PointCloud" => to_json(PointCloud::decode(payload).ok()?),
            _ => None,
        }
    }
}

fn to_json<T: serde::Serialize>(message: T) -> Option<Value> {
    serde_json::to_value(message).ok()
}

/// The unit in the trailing brackets of a schema description: "angle [rad]" gives "rad".
pub fn unit_of(description: &str) -> Option<String> {
    let d = description.trim_end();
    let body = d.strip_suffix(']')?;
    let open = body.rfind('[')?;
    Some(body[open + 1..].to_string())
}

/// Columns of a flat object schema, or None if a property is not a number or string.
fn flat_columns(schema: &Value) -> Option<Vec<Column>> {
    let properties = schema.get("properties")?.as_object()?;
    let mut order: Vec<String> = schema
        .get("required")
        .and_then(Value::as_array)
        .map(|r| {
            r.iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    for key in properties.keys() {
        if !order.contains(key) {
            order.push(key.clone());
        }
    }
    let mut columns = Vec::new();
    for name in order {
        let p = properties.get(&name)?;
        let types: Vec<&str> = match p.get("type")? {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
            _ => return None,
        };
        let numeric = types
            .iter()
            .all(|t| matches!(*t, "number" | "integer" | "null"));
        let string = types.iter().all(|t| matches!(*t, "string" | "null"));
        if !(numeric || string) {
            return None;
        }
        let description = p
            .get("description")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        columns.push(Column {
            unit: unit_of(&description),
            name,
            description,
            numeric,
        });
    }
    Some(columns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_trailing_brackets() {
        assert_eq!(
            unit_of("angle theta of cell 1 [rad]").as_deref(),
            Some("rad")
        );
        assert_eq!(unit_of("torque [N m] ").as_deref(), Some("N m"));
        assert_eq!(unit_of("attenuation F_2/F_1 [-]").as_deref(), Some("-"));
        assert_eq!(unit_of("no unit"), None);
    }
}
