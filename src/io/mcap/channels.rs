//! Every channel of an MCAP file, whatever its topic or encoding: what
//! `rcv-est inspect` lists before (or instead of) the log's streams.
//!
//! Why: a user with a bag recorded by someone else first needs to see what
//! is in it (topics, types, counts, rates) and which of it `fuse` would take,
//! to write the mapping file; this must work on a file `fuse` cannot read.
use std::cell::RefCell;
use std::path::Path;

use serde::Serialize;

use super::read::{scan, ChannelInfo};
use crate::error::Result;
use crate::io::ReadOptions;
use crate::log::stream;

/// One channel of the file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelStats {
    pub topic: String,
    /// Schema name (`sensor_msgs/msg/Imu`), null without a schema.
    pub schema: Option<String>,
    /// Schema encoding (`ros2msg`, `jsonschema`, ...).
    pub schema_encoding: Option<String>,
    /// Message encoding (`cdr`, `json`, ...).
    pub message_encoding: String,
    /// Messages on the channel.
    pub messages: u64,
    /// First and last log time, s.
    pub start_s: Option<f64>,
    pub end_s: Option<f64>,
    /// `end_s - start_s`, s.
    pub span_s: f64,
    /// (messages − 1) / span, Hz.
    pub rate_hz: Option<f64>,
    /// The stream `fuse` would read from it (its topic in the mapping), if any.
    pub stream: Option<String>,
    /// Why `fuse` could not decode it as that stream.
    pub problem: Option<String>,
}

/// What `fuse` would take for one stream.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StreamSource {
    pub stream: String,
    /// The topic the mapping (or the default) names for it.
    pub topic: String,
    /// Messages on that topic (0: no such channel).
    pub messages: u64,
    /// Whether `fuse` needs it (imu, wheels).
    pub required: bool,
    /// Decodable as that stream (a channel with messages and no problem).
    pub usable: bool,
    /// What is wrong, or what would provide it (the mapping keys to set).
    pub note: Option<String>,
}

/// The channels of an MCAP file and the streams `fuse` would take from it.
pub fn channels(path: &Path, opts: &ReadOptions) -> Result<(Vec<ChannelStats>, Vec<StreamSource>)> {
    let list: RefCell<Vec<ChannelStats>> = RefCell::new(Vec::new());
    scan(
        path,
        |info: &ChannelInfo| {
            let (schema, schema_encoding) = match &info.schema {
                Ok(Some((n, e))) => (Some(n.clone()), Some(e.clone())),
                _ => (None, None),
            };
            let (stream, problem) = match super::read::channel_problem(info, opts) {
                Some((s, p)) => (Some(s.to_string()), p),
                None => (None, None),
            };
            let mut l = list.borrow_mut();
            l.push(ChannelStats {
                topic: info.topic.clone(),
                schema,
                schema_encoding,
                message_encoding: info.message_encoding.clone(),
                messages: 0,
                start_s: None,
                end_s: None,
                span_s: 0.0,
                rate_hz: None,
                stream,
                problem,
            });
            Some(l.len() - 1)
        },
        |i, log_time, _data, _offset| {
            let t = log_time as f64 / 1e9;
            let mut l = list.borrow_mut();
            let c = &mut l[i];
            c.messages += 1;
            c.start_s = Some(c.start_s.map_or(t, |s: f64| s.min(t)));
            c.end_s = Some(c.end_s.map_or(t, |s: f64| s.max(t)));
            Ok(())
        },
    )?;
    let mut list = list.into_inner();
    for c in &mut list {
        if let (Some(a), Some(b)) = (c.start_s, c.end_s) {
            c.span_s = b - a;
            c.rate_hz = (c.messages > 1 && b > a).then(|| (c.messages - 1) as f64 / (b - a));
        }
    }
    let sources = stream::ALL
        .iter()
        .map(|name| {
            let topic = opts.mapping.topic(name);
            let on: Vec<&ChannelStats> = list.iter().filter(|c| c.topic == topic).collect();
            let messages = on.iter().map(|c| c.messages).sum();
            let problem = on.iter().find_map(|c| c.problem.clone());
            let required = matches!(*name, stream::IMU | stream::WHEELS);
            let usable = messages > 0 && problem.is_none();
            let note = if let Some(p) = problem {
                Some(p)
            } else if messages == 0 {
                let what = if on.is_empty() {
                    format!("no channel on `{topic}`")
                } else {
                    format!("no messages on `{topic}`")
                };
                let needed = match *name {
                    stream::IMU | stream::WHEELS => "required",
                    stream::STEERING => "optional: without it the tyre model is off",
                    stream::GPS => "optional: without it dead reckoning only",
                    _ => "optional",
                };
                Some(format!(
                    "{what} ({needed}); to provide it set {}",
                    super::dynamic::mapping_hint(name)
                ))
            } else {
                None
            };
            StreamSource {
                stream: name.to_string(),
                topic,
                messages,
                required,
                usable,
                note,
            }
        })
        .collect();
    Ok((list, sources))
}
