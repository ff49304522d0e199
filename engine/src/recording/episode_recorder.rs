use std::collections::BTreeMap;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

use base64::prelude::*;
use image::RgbImage;
use image::codecs::png::PngEncoder;
use mcap::records::MessageHeader;
use mcap::{Compression, McapError, WriteOptions, Writer};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;

use super::messages::{COMPRESSED_IMAGE_SCHEMA_NAME, Topic, compressed_image_schema, step_time};
use super::{
    CompressedImageMessage, EpisodeEndMessage, EpisodeStartMessage, GOAL_IMAGE_TOPIC, StepMessage,
    Timestamp, panorama_topic, slot_frame,
};
use crate::output::AtomicFile;

/// The MCAP schema encoding of JSON Schema.
const SCHEMA_ENCODING: &str = "jsonschema";
/// The MCAP message encoding of JSON.
const MESSAGE_ENCODING: &str = "json";

/// Why a recording could not be written. Every error names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created, written or renamed into place.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: io::Error },
    /// The MCAP writer failed.
    #[error("{}: MCAP: {source}", path.display())]
    Mcap { path: PathBuf, source: McapError },
    /// A message or schema could not be encoded as JSON.
    #[error("{}: cannot encode for {topic}: {source}", path.display())]
    Encode {
        path: PathBuf,
        topic: String,
        source: serde_json::Error,
    },
    /// An image could not be encoded as PNG.
    #[error("{}: cannot PNG-encode an image for {topic}: {source}", path.display())]
    Png {
        path: PathBuf,
        topic: String,
        source: image::ImageError,
    },
}

/// A channel of the file and the number of messages written on it so far.
#[derive(Clone, Copy, Debug)]
struct Channel {
    id: u16,
    sequence: u32,
}

/// Writes episodes as an MCAP file that Foxglove and the standard MCAP readers open: one channel
/// per message type, JSON messages with JSON Schemas, LZ4-compressed chunks.
///
/// Images (panoramas and goal images) go on channels of their own with Foxglove's
/// `foxglove.CompressedImage` schema; each image channel, and the schema, is added with its first
/// message, so a recording without images has none.
///
/// Message times come from the simulation step (`step × 100 ms`), so identical input gives a
/// byte-identical file. The file is written under a temporary name and appears at its path only
/// when [`EpisodeRecorder::finish`] succeeds; a recorder dropped unfinished leaves nothing.
pub struct EpisodeRecorder {
    path: PathBuf,
    writer: Writer<BufWriter<AtomicFile>>,
    /// The channels of the vxn messages, indexed like [`Topic::ALL`].
    channels: [Channel; 3],
    /// The `foxglove.CompressedImage` schema, once the first image is written.
    image_schema: Option<u16>,
    /// The image channels by topic, each added with its first image.
    image_channels: BTreeMap<String, Channel>,
}

impl EpisodeRecorder {
    /// Starts a recording that [`EpisodeRecorder::finish`] will place at `path` (missing
    /// directories are created).
    pub fn create(path: &Path) -> Result<Self, RecordingError> {
        let file = AtomicFile::create(path).map_err(|source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let writer = WriteOptions::new()
            .compression(Some(Compression::Lz4))
            .profile("")
            .library(concat!("vxn-engine/", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|source| RecordingError::Mcap {
                path: path.to_path_buf(),
                source,
            })?;
        let mut recorder = Self {
            path: path.to_path_buf(),
            writer,
            channels: [Channel { id: 0, sequence: 0 }; 3],
            image_schema: None,
            image_channels: BTreeMap::new(),
        };
        for topic in Topic::ALL {
            let schema = recorder.add_schema(topic.schema_name(), &topic.schema(), topic.name())?;
            recorder.channels[topic as usize] = recorder.add_channel(schema, topic.name())?;
        }
        Ok(recorder)
    }

    /// Records one agent's step on `/agent/step`.
    pub fn record_step(&mut self, message: &StepMessage) -> Result<(), RecordingError> {
        self.write(Topic::AgentStep, message.step, message)
    }

    /// Records an episode beginning on `/episode/start`.
    pub fn record_start(&mut self, message: &EpisodeStartMessage) -> Result<(), RecordingError> {
        self.write(Topic::EpisodeStart, message.step, message)
    }

    /// Records an episode ending on `/episode/end`.
    pub fn record_end(&mut self, message: &EpisodeEndMessage) -> Result<(), RecordingError> {
        self.write(Topic::EpisodeEnd, message.step, message)
    }

    /// Records the panorama pictures of several slots at step `step`, each as a PNG on
    /// `/agent/<slot>/panorama` with frame `slot_<slot>`, in the order given. The pictures are
    /// encoded in parallel.
    pub fn record_panoramas(
        &mut self,
        step: u64,
        panoramas: &[(u32, RgbImage)],
    ) -> Result<(), RecordingError> {
        let path = &self.path;
        let encoded: Vec<(String, Result<Vec<u8>, RecordingError>)> = panoramas
            .par_iter()
            .map(|(slot, picture)| {
                let topic = panorama_topic(*slot);
                let data = encode_image(path, &topic, step, slot_frame(*slot), picture);
                (topic, data)
            })
            .collect();
        for (topic, data) in encoded {
            self.write_image(&topic, step, &data?)?;
        }
        Ok(())
    }

    /// Records the goal image of the episode beginning in `slot` at step `step`, as a PNG on
    /// `/episode/goal_image` with frame `slot_<slot>`.
    pub fn record_goal_image(
        &mut self,
        step: u64,
        slot: u32,
        picture: &RgbImage,
    ) -> Result<(), RecordingError> {
        let data = encode_image(
            &self.path,
            GOAL_IMAGE_TOPIC,
            step,
            slot_frame(slot),
            picture,
        )?;
        self.write_image(GOAL_IMAGE_TOPIC, step, &data)
    }

    fn write(
        &mut self,
        topic: Topic,
        step: u64,
        message: &impl Serialize,
    ) -> Result<(), RecordingError> {
        let data = encode_json(&self.path, topic.name(), message)?;
        let channel = &mut self.channels[topic as usize];
        write_message(&mut self.writer, &self.path, channel, step, &data)
    }

    /// Writes an encoded image message on `topic`, adding the channel (and the image schema)
    /// first if this is its first message.
    fn write_image(&mut self, topic: &str, step: u64, data: &[u8]) -> Result<(), RecordingError> {
        if !self.image_channels.contains_key(topic) {
            let schema = match self.image_schema {
                Some(schema) => schema,
                None => {
                    let schema = self.add_schema(
                        COMPRESSED_IMAGE_SCHEMA_NAME,
                        &compressed_image_schema(),
                        topic,
                    )?;
                    *self.image_schema.insert(schema)
                }
            };
            let channel = self.add_channel(schema, topic)?;
            self.image_channels.insert(topic.to_owned(), channel);
        }
        let channel = self
            .image_channels
            .get_mut(topic)
            .expect("the channel was added above");
        write_message(&mut self.writer, &self.path, channel, step, data)
    }

    /// Adds a JSON Schema named `name`, first used on `topic`.
    fn add_schema(
        &mut self,
        name: &str,
        schema: &Value,
        topic: &str,
    ) -> Result<u16, RecordingError> {
        let schema = encode_json(&self.path, topic, schema)?;
        self.writer
            .add_schema(name, SCHEMA_ENCODING, &schema)
            .map_err(|source| self.mcap_error(source))
    }

    /// Adds the channel `topic` of JSON messages with schema `schema`.
    fn add_channel(&mut self, schema: u16, topic: &str) -> Result<Channel, RecordingError> {
        let id = self
            .writer
            .add_channel(schema, topic, MESSAGE_ENCODING, &BTreeMap::new())
            .map_err(|source| self.mcap_error(source))?;
        Ok(Channel { id, sequence: 0 })
    }

    fn mcap_error(&self, source: McapError) -> RecordingError {
        RecordingError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// Writes the summary and index, syncs the file and renames it into place.
    pub fn finish(mut self) -> Result<(), RecordingError> {
        self.writer
            .finish()
            .map_err(|source| self.mcap_error(source))?;
        let io_error = |source| RecordingError::Io {
            path: self.path.clone(),
            source,
        };
        let file = self
            .writer
            .into_inner()
            .into_inner()
            .map_err(|error| io_error(error.into_error()))?;
        file.commit().map_err(io_error)
    }
}

/// Writes one message of step `step` on `channel` of the file at `path`.
fn write_message(
    writer: &mut Writer<BufWriter<AtomicFile>>,
    path: &Path,
    channel: &mut Channel,
    step: u64,
    data: &[u8],
) -> Result<(), RecordingError> {
    let time = step_time(step);
    let header = MessageHeader {
        channel_id: channel.id,
        sequence: channel.sequence,
        log_time: time,
        publish_time: time,
    };
    channel.sequence = channel.sequence.wrapping_add(1);
    writer
        .write_to_known_channel(&header, data)
        .map_err(|source| RecordingError::Mcap {
            path: path.to_path_buf(),
            source,
        })
}

/// `value` as JSON, for `topic` of the file at `path`.
fn encode_json(
    path: &Path,
    topic: &str,
    value: &impl Serialize,
) -> Result<Vec<u8>, RecordingError> {
    serde_json::to_vec(value).map_err(|source| RecordingError::Encode {
        path: path.to_path_buf(),
        topic: topic.to_owned(),
        source,
    })
}

/// The JSON `foxglove.CompressedImage` message of `picture` as a PNG taken at step `step`, for
/// `topic` of the file at `path`.
fn encode_image(
    path: &Path,
    topic: &str,
    step: u64,
    frame_id: String,
    picture: &RgbImage,
) -> Result<Vec<u8>, RecordingError> {
    let mut png = Vec::new();
    picture
        .write_with_encoder(PngEncoder::new(&mut png))
        .map_err(|source| RecordingError::Png {
            path: path.to_path_buf(),
            topic: topic.to_owned(),
            source,
        })?;
    let message = CompressedImageMessage {
        timestamp: Timestamp::of_step(step),
        frame_id,
        data: BASE64_STANDARD.encode(&png),
        format: "png".to_owned(),
    };
    encode_json(path, topic, &message)
}
