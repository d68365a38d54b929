//! Decoding a message of a wanted channel into a sample: JSON objects with
//! the SPEC's CSV columns, ROS 2 CDR `Imu` and `NavSatFix`; the decode
//! warnings and the required-stream checks.

use super::*;

/// JSON field names and unit conversions of one stream, from the mapping.
///
/// As in the CSV reader, a canonical column is found (1) under the name the
/// mapping gives it (with its scale and offset), else (2) under its SPEC
/// name, else (3) for a radian angle or rate under `NAME_deg` / `NAME_deg_s`
/// (degrees, deg/s), for a column kept in degrees (lat, lon, course, yaw)
/// under `NAME_rad`. JSON keys match exactly (case-sensitive).
pub(super) struct JsonCols {
    /// Accepted field names, primaries (one per canonical column, in
    /// canonical order) first, then the alternates.
    names: Vec<String>,
    /// Per name: (canonical column index, scale, offset); SPEC value =
    /// raw · scale + offset.
    convert: Vec<(usize, f64, f64)>,
}

impl JsonCols {
    pub(super) fn new(opts: &ReadOptions, s: Stream) -> Self {
        let mut names = Vec::new();
        let mut convert = Vec::new();
        let mut alternates = Vec::new();
        for (i, col) in columns(s).iter().enumerate() {
            if let Some(spec) = opts.mapping.mapped_column(s.name(), col) {
                names.push(spec.name.clone());
                convert.push((i, spec.scale, spec.offset));
                continue;
            }
            names.push(col.to_string());
            convert.push((i, 1.0, 0.0));
            let Some(canon) = crate::io::mapping::canonical(s.name(), col) else {
                continue;
            };
            match canon.quantity {
                Quantity::Angle | Quantity::AngularRate if canon.factor == 1.0 => {
                    alternates.push((format!("{col}_deg"), (i, DEG, 0.0)));
                    alternates.push((format!("{col}_deg_s"), (i, DEG, 0.0)));
                }
                Quantity::Angle => alternates.push((format!("{col}_rad"), (i, 1.0 / DEG, 0.0))),
                _ => {}
            }
        }
        for (n, c) in alternates {
            names.push(n);
            convert.push(c);
        }
        JsonCols { names, convert }
    }
}

pub(super) const DEG: f64 = std::f64::consts::PI / 180.0;
/// Room for the accepted field names of any stream.
pub(super) const MAX_KEYS: usize = 32;

/// How the messages of one channel are decoded.
pub(super) enum Decoder {
    Json,
    CdrImu,
    CdrNavSatFix,
    /// Any ROS 2 type, by the channel's schema text and the mapping's
    /// `field` paths ([`super::ros2dyn`]).
    CdrDynamic(Box<crate::io::mcap::dynamic::DynChannel>),
}

/// A channel on one of the log's topics.
pub(super) struct ChannelState {
    pub(super) stream: Stream,
    pub(super) topic: String,
    /// The decoder, or why there is none.
    pub(super) decoder: std::result::Result<Decoder, String>,
}

/// A message that did not decode: the field and why.
pub(super) struct BadMessage {
    field: String,
    message: String,
}

pub(super) fn bad(field: impl Into<String>, message: impl Into<String>) -> BadMessage {
    BadMessage {
        field: field.into(),
        message: message.into(),
    }
}

/// Everything gathered while streaming through the file.
pub(super) struct State<'a, I = ImuSample> {
    pub(super) path: &'a Path,
    pub(super) opts: &'a ReadOptions,
    pub(super) json: PerStream<JsonCols>,
    pub(super) log: Log<I>,
    pub(super) wheel_unit: Option<WheelUnit>,
    /// Every channel's topic and message encoding (for the "missing topic" message).
    pub(super) all_topics: BTreeMap<String, String>,
    pub(super) no_fix: u64,
    /// Wheels messages read from a single vehicle speed `v`.
    pub(super) single_speed: u64,
    pub(super) first_bad: BTreeMap<&'static str, String>,
    pub(super) messages: u64,
    /// `log_time` − t (ns) of the first [`CLOCK_SAMPLES`] samples whose
    /// `log_time` is UNIX time and whose t is not ([`State::finish`] takes
    /// their median as [`Log::unix_offset_ns`]).
    pub(super) clock: Vec<i64>,
}

/// A `log_time` or `t` at or after 2000-01-01T00:00:00Z counts as UNIX time
/// (ns): a recorder's clock since boot or since the log's start is hours,
/// not decades.
pub(super) const UNIX_MIN_NS: u64 = 946_684_800 * 1_000_000_000;
/// How many samples [`State::clock`] keeps: the median of this many
/// differences is robust to a few late messages, and bounded in memory.
const CLOCK_SAMPLES: usize = 1000;

/// The state of a channel on one of the log's topics, `None` for others.
pub(super) fn channel_state(
    topics: &[(String, Stream)],
    info: &ChannelInfo,
    opts: &ReadOptions,
) -> Option<ChannelState> {
    let topic = &info.topic;
    let stream = topics.iter().find(|(t, _)| t == topic).map(|(_, s)| *s)?;
    let schema = match &info.schema {
        Ok(s) => s.as_ref(),
        Err(id) => {
            return Some(ChannelState {
                stream,
                decoder: Err(format!(
                    "channel on topic `{topic}` refers to schema id {id}, \
                     which is not in the file"
                )),
                topic: topic.clone(),
            })
        }
    };
    let decoder = match (info.message_encoding.as_str(), schema) {
        ("json", None) => Ok(Decoder::Json),
        ("json", Some((_, enc))) if enc == "jsonschema" => Ok(Decoder::Json),
        ("cdr", Some((name, enc))) if enc == "ros2msg" => {
            let by_field =
                crate::io::mcap::dynamic::has_field_mapping(&opts.mapping, stream.name());
            match (stream, name.as_str()) {
                (Stream::Imu, ros2::IMU_NAME) if !by_field => Ok(Decoder::CdrImu),
                (Stream::Gps, ros2::NAVSATFIX_NAME) if !by_field => Ok(Decoder::CdrNavSatFix),
                _ => crate::io::mcap::dynamic::DynChannel::new(
                    stream.name(),
                    columns(stream),
                    topic,
                    name,
                    info.schema_text.as_deref(),
                    &opts.mapping,
                )
                .map(|d| Decoder::CdrDynamic(Box::new(d))),
            }
        }
        (enc, schema) => Err(format!(
            "topic `{topic}`: message encoding `{enc}`{} is not supported \
             (supported: `json` with schema encoding `jsonschema` or none, \
             `cdr` with `ros2msg` schemas)",
            match schema {
                Some((name, senc)) => format!(" with schema `{name}` (schema encoding `{senc}`)"),
                None => " without a schema".into(),
            }
        )),
    };
    Some(ChannelState {
        stream,
        topic: topic.clone(),
        decoder,
    })
}

impl<'a, I: ImuReading> State<'a, I> {
    pub(super) fn new(path: &'a Path, opts: &'a ReadOptions) -> Self {
        let json = PerStream::from_fn(|s| JsonCols::new(opts, s));
        State {
            path,
            opts,
            json,
            log: Log {
                source: path.display().to_string(),
                ..Log::default()
            },
            wheel_unit: None,
            all_topics: BTreeMap::new(),
            no_fix: 0,
            single_speed: 0,
            first_bad: BTreeMap::new(),
            messages: 0,
            clock: Vec::new(),
        }
    }

    /// Notes the difference of a sample's `log_time` (ns) and its `t` (s)
    /// when the first is UNIX time and the second is not.
    fn note_clock(&mut self, log_time: u64, t: f64) {
        let t_ns = (t * 1e9).round();
        if self.clock.len() < CLOCK_SAMPLES
            && log_time >= UNIX_MIN_NS
            && t_ns.is_finite()
            && t_ns.abs() < UNIX_MIN_NS as f64
        {
            self.clock.push(log_time as i64 - t_ns as i64);
        }
    }

    /// Decodes one message of a wanted channel: its sample, None when it
    /// gives none (a no-fix GPS message, or a bad message skipped with
    /// `skip_bad_rows`, counted in `log.bad_rows`).
    pub(super) fn on_message(
        &mut self,
        channel: &ChannelState,
        log_time: u64,
        data: &[u8],
        offset: u64,
    ) -> Result<Option<Sample>> {
        let (stream, topic) = (channel.stream, &channel.topic);
        let decoder = match &channel.decoder {
            Ok(d) => d,
            Err(message) => return Err(mcap_err(self.path, offset, message.clone())),
        };
        self.messages += 1;
        let t_log = log_time as f64 / 1e9;
        let result = match decoder {
            Decoder::Json => self.json_message(stream, data, t_log),
            Decoder::CdrImu => self.cdr_imu(data, t_log),
            Decoder::CdrNavSatFix => self.cdr_fix(data, t_log),
            Decoder::CdrDynamic(d) => {
                let mut v = [None; MAX_COLS];
                d.decode(data, t_log, &mut v)
                    .map_err(|e| bad(e.field, e.message))
                    .and_then(|t| self.sample(stream, v, t, &d.names))
            }
        };
        let b = match result {
            Ok(sample) => {
                if let Some(x) = &sample {
                    self.note_clock(log_time, x.t());
                }
                return Ok(sample);
            }
            Err(b) => b,
        };
        let what = format!(
            "topic `{topic}`, message at log time {t_log:.9} s: field `{}`: {}",
            b.field, b.message
        );
        if !self.opts.skip_bad_rows {
            return Err(mcap_err(self.path, offset, what));
        }
        *self
            .log
            .bad_rows
            .entry(stream.name().to_string())
            .or_insert(0) += 1;
        self.first_bad.entry(stream.name()).or_insert(what);
        Ok(None)
    }

    pub(super) fn json_message(
        &mut self,
        stream: Stream,
        data: &[u8],
        t_log: f64,
    ) -> std::result::Result<Option<Sample>, BadMessage> {
        let cols = &self.json[stream];
        let mut raw = [None; MAX_KEYS];
        let mut failed = None;
        {
            let seed = JsonFields {
                names: &cols.names,
                out: &mut raw,
                failed: &mut failed,
            };
            let mut de = serde_json::Deserializer::from_slice(data);
            if let Err(e) = seed.deserialize(&mut de).and_then(|_| de.end()) {
                let field = failed.map_or("(message)".to_string(), |i| cols.names[i].clone());
                return Err(bad(field, e.to_string()));
            }
        }
        // Canonical values: the first accepted name present wins.
        let mut v = [None; MAX_COLS];
        for (k, x) in raw.iter().enumerate().take(cols.names.len()) {
            let (i, scale, offset) = cols.convert[k];
            if let (Some(x), None) = (x, v[i]) {
                v[i] = Some(if scale != 1.0 || offset != 0.0 {
                    x * scale + offset
                } else {
                    *x
                });
            }
        }
        let t = v[0].unwrap_or(t_log);
        let names = std::mem::take(&mut self.json[stream].names);
        let r = self.sample(stream, v, t, &names);
        self.json[stream].names = names;
        r
    }

    /// The sample of `stream` at time `t` from its canonical column values
    /// `v` (in the stream's column order); `names` are the source names of
    /// the columns, for errors.
    pub(super) fn sample(
        &mut self,
        stream: Stream,
        v: [Option<f64>; MAX_COLS],
        t: f64,
        names: &[String],
    ) -> std::result::Result<Option<Sample>, BadMessage> {
        let need = |i: usize| v[i].ok_or_else(|| bad(names[i].clone(), "missing"));
        Ok(Some(match stream {
            Stream::Imu => {
                let s = ImuSample {
                    t,
                    ax: v[1],
                    ay: need(2)?,
                    az: v[3],
                    gx: v[4],
                    gy: v[5],
                    gz: need(6)?,
                };
                Sample::Imu(s)
            }
            Stream::Wheels => {
                let has = |r: std::ops::Range<usize>| r.clone().all(|i| v[i].is_some());
                let unit = match self.wheel_unit {
                    Some(u) => u,
                    None if has(1..5) => WheelUnit::AngularRadPerS,
                    None if has(5..9) || v[9].is_some() => WheelUnit::LinearMPerS,
                    None => {
                        let i = (1..5).find(|i| v[*i].is_none()).unwrap_or(1);
                        return Err(bad(
                            names[i].clone(),
                            "missing (a wheels message has all of w_*, all of v_*, or v)",
                        ));
                    }
                };
                if unit == WheelUnit::LinearMPerS && !has(5..9) {
                    if let Some(speed) = v[9] {
                        // One vehicle speed: the speed of every wheel (the
                        // estimator reads four equal speeds as one).
                        self.single_speed += 1;
                        self.wheel_unit = Some(unit);
                        return Ok(Some(Sample::Wheels(WheelSample {
                            t,
                            speed: [speed; 4],
                        })));
                    }
                }
                let base = match unit {
                    WheelUnit::AngularRadPerS => 1,
                    WheelUnit::LinearMPerS => 5,
                };
                let speed = [
                    need(base)?,
                    need(base + 1)?,
                    need(base + 2)?,
                    need(base + 3)?,
                ];
                self.wheel_unit = Some(unit);
                Sample::Wheels(WheelSample { t, speed })
            }
            Stream::Steering => {
                // As the CSV reader: d_fl and d_fr (rear 0 when absent, a
                // front-steered car) before sw.
                let angle = match (v[1], v[2], v[5]) {
                    (Some(fl), Some(fr), _) => {
                        SteerAngle::RoadWheels([fl, fr, v[3].unwrap_or(0.0), v[4].unwrap_or(0.0)])
                    }
                    (_, _, Some(sw)) => SteerAngle::SteeringWheel(sw),
                    (fl, fr, None) => {
                        let i = match (fl, fr) {
                            (Some(_), _) => 2,
                            (_, Some(_)) => 1,
                            _ => 5,
                        };
                        return Err(bad(
                            names[i].clone(),
                            "missing (a steering message has d_fl and d_fr, or sw)",
                        ));
                    }
                };
                Sample::Steering(SteeringSample { t, angle })
            }
            Stream::Gps => {
                let (lat, lon) = (need(1)?, need(2)?);
                check_lat_lon(lat, lon, &names[1], &names[2])?;
                Sample::Gps(GpsFix {
                    t,
                    lat,
                    lon,
                    alt: v[3],
                    course: v[4],
                    speed: v[5],
                    hacc: v[6],
                })
            }
            Stream::Road => Sample::Road(RoadSample {
                t,
                bank: need(1)?,
                slope: need(2)?,
            }),
            Stream::Truth => {
                let (lat, lon) = (need(1)?, need(2)?);
                check_lat_lon(lat, lon, &names[1], &names[2])?;
                Sample::Truth(RefSample {
                    t,
                    lat,
                    lon,
                    alt: v[3],
                    vx: v[4],
                    vy: v[5],
                    yaw: v[6],
                    yaw_rate: v[7],
                })
            }
        }))
    }

    pub(super) fn cdr_imu(
        &mut self,
        data: &[u8],
        t_log: f64,
    ) -> std::result::Result<Option<Sample>, BadMessage> {
        let m = ros2::decode_imu(data).map_err(|e| bad(e.field, e.message))?;
        let finite = |x: f64| x.is_finite().then_some(x);
        let a = m.linear_acceleration;
        let g = m.angular_velocity;
        let ay = finite(a.y).ok_or_else(|| bad("linear_acceleration.y", "not a number"))?;
        let gz = finite(g.z).ok_or_else(|| bad("angular_velocity.z", "not a number"))?;
        Ok(Some(Sample::Imu(ImuSample {
            t: m.header.stamp.seconds().unwrap_or(t_log),
            ax: finite(a.x),
            ay,
            az: finite(a.z),
            gx: finite(g.x),
            gy: finite(g.y),
            gz,
        })))
    }

    pub(super) fn cdr_fix(
        &mut self,
        data: &[u8],
        t_log: f64,
    ) -> std::result::Result<Option<Sample>, BadMessage> {
        let m = ros2::decode_navsatfix(data).map_err(|e| bad(e.field, e.message))?;
        if m.status.status < 0 {
            self.no_fix += 1;
            return Ok(None);
        }
        check_lat_lon(m.latitude, m.longitude, "latitude", "longitude")?;
        let hacc = if m.position_covariance_type > 0 {
            let c = m.position_covariance;
            let h = (0.5 * (c[0] + c[4])).sqrt();
            if !h.is_finite() {
                return Err(bad(
                    "position_covariance",
                    format!("east/north variances {} and {} are not usable", c[0], c[4]),
                ));
            }
            Some(h)
        } else {
            None
        };
        Ok(Some(Sample::Gps(GpsFix {
            t: m.header.stamp.seconds().unwrap_or(t_log),
            lat: m.latitude,
            lon: m.longitude,
            alt: m.altitude.is_finite().then_some(m.altitude),
            course: None,
            speed: None,
            hacc,
        })))
    }

    pub(super) fn finish(mut self, truncated: Option<u64>) -> Result<Log<I>> {
        let path = self.path;
        let mut w = self.decode_warnings();
        self.log.warnings.append(&mut w);
        self.log.wheel_unit = self.wheel_unit.unwrap_or_default();
        if !self.clock.is_empty() {
            // The median (the upper one of an even count): integer ns, exact.
            let k = self.clock.len() / 2;
            self.clock.select_nth_unstable(k);
            self.log.unix_offset_ns = Some(self.clock[k]);
        }
        let counts = PerStream::from_fn(|s| self.log.len_of(s.name()) as u64);
        self.check_required(&counts, truncated)?;
        if let Some(w) = self.no_gps_warning(counts[Stream::Gps]) {
            self.log.warnings.push(w);
        }
        // Sorts streams that are not in time order (MCAP file order need not
        // be the stamps' order), with a warning; drops exact repeats.
        crate::io::checks::finish_log(&mut self.log, path)?;
        Ok(self.log)
    }

    /// The warnings of the decoding, in order: the skipped bad messages
    /// per stream, the skipped no-fix GPS messages.
    pub(super) fn decode_warnings(&self) -> Vec<String> {
        let path = self.path;
        let mut out = Vec::new();
        for (stream, what) in &self.first_bad {
            let n = self.log.bad_rows.get(*stream).copied().unwrap_or(0);
            out.push(format!(
                "{}: {n} {stream} message(s) skipped that did not decode; first: {what}",
                path.display()
            ));
        }
        if self.no_fix > 0 {
            out.push(format!(
                "{}: {} NavSatFix message(s) with status -1 (no fix) skipped",
                path.display(),
                self.no_fix
            ));
        }
        if self.single_speed > 0 {
            out.push(format!(
                "{}: topic `{}`: one vehicle speed `v` per message ({}) read as the \
                 speed of all four wheels",
                path.display(),
                self.opts.mapping.topic(stream::WHEELS),
                crate::log::count_text(self.single_speed, "message", "messages")
            ));
        }
        out
    }

    /// The warning of a log without GPS fixes (`gps`: fixes decoded).
    pub(super) fn no_gps_warning(&self, gps: u64) -> Option<String> {
        (gps == 0).then(|| {
            format!(
                "{}: no messages on topic `{}`: no GPS fixes, dead reckoning only",
                self.path.display(),
                self.opts.mapping.topic(stream::GPS)
            )
        })
    }

    /// The error of a required stream without samples (`counts`: samples
    /// decoded per stream).
    pub(super) fn check_required(
        &self,
        counts: &PerStream<u64>,
        truncated: Option<u64>,
    ) -> Result<()> {
        let log = &self.log;
        let mut missing = Vec::new();
        for s in REQUIRED {
            if counts[s] == 0 {
                let topic = self.opts.mapping.topic(s.name());
                let skipped = log.bad_rows.get(s.name()).copied().unwrap_or(0);
                missing.push(if skipped > 0 {
                    format!(
                        "all {skipped} messages on topic `{topic}` (the required {} stream) \
                         were skipped as bad",
                        s.name()
                    )
                } else {
                    format!(
                        "no messages on topic `{topic}` (the {} stream, required; set {})",
                        s.name(),
                        crate::io::mcap::dynamic::mapping_hint(s.name())
                    )
                });
            }
        }
        if missing.is_empty() {
            return Ok(());
        }
        let seen = if self.all_topics.is_empty() {
            "none".to_string()
        } else {
            self.all_topics
                .iter()
                .map(|(t, e)| format!("`{t}` ({e})"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut message = format!(
            "{}; channels in the file: {seen} (a mapping file can name other topics; \
             `rcv-est inspect` lists them)",
            missing.join("; ")
        );
        if let Some(at) = truncated {
            message.push_str(&format!(" (the file is truncated at byte offset {at})"));
        }
        Err(Error::BadLog {
            path: self.path.into(),
            message,
        })
    }
}

pub(super) fn check_lat_lon(
    lat: f64,
    lon: f64,
    lat_name: &str,
    lon_name: &str,
) -> std::result::Result<(), BadMessage> {
    if !(-90.0..=90.0).contains(&lat) {
        return Err(bad(lat_name, format!("{lat} is not a latitude in degrees")));
    }
    if !(-180.0..=360.0).contains(&lon) {
        return Err(bad(
            lon_name,
            format!("{lon} is not a longitude in degrees"),
        ));
    }
    Ok(())
}

/// Decodes a JSON object's wanted fields into `out` without building a
/// map: each key is looked up among `names`; other keys are skipped. Values
/// must be numbers or null (null = absent). `failed` names the field whose
/// value was being read if decoding fails.
pub(super) struct JsonFields<'a> {
    pub(super) names: &'a [String],
    pub(super) out: &'a mut [Option<f64>],
    pub(super) failed: &'a mut Option<usize>,
}

impl<'de> DeserializeSeed<'de> for JsonFields<'_> {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> std::result::Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for JsonFields<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON object")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<(), A::Error> {
        while let Some(key) = map.next_key_seed(KeyIndex(self.names))? {
            match key {
                Some(i) => {
                    *self.failed = Some(i);
                    self.out[i] = map.next_value::<Option<f64>>()?;
                    *self.failed = None;
                }
                None => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        Ok(())
    }
}

/// A JSON key as its index among the wanted names.
pub(super) struct KeyIndex<'a>(&'a [String]);

impl<'de> DeserializeSeed<'de> for KeyIndex<'_> {
    type Value = Option<usize>;
    fn deserialize<D: serde::Deserializer<'de>>(
        self,
        d: D,
    ) -> std::result::Result<Option<usize>, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for KeyIndex<'_> {
    type Value = Option<usize>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a field name")
    }
    fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Option<usize>, E> {
        Ok(self.0.iter().position(|n| n == v))
    }
}
