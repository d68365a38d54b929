//! ROS 2 messages of any type, decoded from the bag's own `ros2msg` schema.
//!
//! Why: rosbag2 stores, with each channel, the `.msg` text of its type
//! followed by every type it uses (each after a line of `=` and
//! `MSG: pkg/Type`). With it a mapping file can take any numeric field of any
//! message (`twist.twist.linear.x` of a `nav_msgs/msg/Odometry`,
//! `velocity[2]` of a `sensor_msgs/msg/JointState`) without code for that
//! type.
//!
//! No kept crate does both the schema and the CDR walk (checked: `ros2msg`
//! parses single `.msg` files only, `ros2_message` 0.0.5 is untested,
//! little-endian only and unmaintained since 2024), so both are here:
//! [`Schema::parse`] reads the schema text; [`Plan`] holds the numeric
//! fields wanted (dotted paths with array indices, checked against the
//! schema once per channel) and [`Plan::decode`] walks one CDR message,
//! reading those fields and skipping the rest (strings, sequences, nested
//! messages), by the plain CDR rules of ROS 2: alignment of each primitive
//! to its size (at most 8) counted from after the 4-byte encapsulation
//! header, strings and sequences as a u32 count first, fixed arrays
//! without one. Every length is checked against the bytes left.
use std::collections::HashMap;

/// A primitive ROS 2 type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Prim {
    Bool,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Prim {
    fn parse(s: &str) -> Option<Prim> {
        Some(match s {
            "bool" => Prim::Bool,
            "int8" => Prim::I8,
            "uint8" | "byte" | "char" => Prim::U8,
            "int16" => Prim::I16,
            "uint16" => Prim::U16,
            "int32" => Prim::I32,
            "uint32" => Prim::U32,
            "int64" => Prim::I64,
            "uint64" => Prim::U64,
            "float32" => Prim::F32,
            "float64" => Prim::F64,
            _ => return None,
        })
    }

    /// Size on the wire, bytes (also its alignment).
    fn size(self) -> usize {
        match self {
            Prim::Bool | Prim::I8 | Prim::U8 => 1,
            Prim::I16 | Prim::U16 => 2,
            Prim::I32 | Prim::U32 | Prim::F32 => 4,
            Prim::I64 | Prim::U64 | Prim::F64 => 8,
        }
    }
}

/// What one element of a field is.
#[derive(Debug, Clone, PartialEq)]
enum Base {
    Prim(Prim),
    Str,
    WStr,
    /// A message type, its index in [`Schema::defs`].
    Msg(usize),
}

/// How many elements a field has.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Arity {
    One,
    Fixed(usize),
    /// A sequence (bounded or not): a u32 count on the wire.
    Seq,
}

#[derive(Debug, Clone, PartialEq)]
struct Field {
    name: String,
    base: Base,
    arity: Arity,
}

#[derive(Debug, Clone, PartialEq)]
struct MsgDef {
    /// `pkg/Type`.
    name: String,
    fields: Vec<Field>,
}

/// The parsed schema of one channel: the message type (`defs[0]`) and every
/// type it uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Schema {
    defs: Vec<MsgDef>,
}

/// `pkg/msg/Type` → `pkg/Type`.
fn normalize(name: &str) -> String {
    let mut parts: Vec<&str> = name.split('/').collect();
    if parts.len() == 3 && parts[1] == "msg" {
        parts.remove(1);
    }
    parts.join("/")
}

/// The field types of a `.msg` section before type names are resolved.
type RawFields = Vec<(String, String, Arity)>;

impl Schema {
    /// Parses the `ros2msg` text of a channel whose schema is named `name`
    /// (e.g. `nav_msgs/msg/Odometry`). Errors name the line.
    pub fn parse(name: &str, text: &str) -> Result<Schema, String> {
        // Sections: (type name, fields as (type, field name, arity)).
        let mut sections: Vec<(String, RawFields)> = vec![(normalize(name), Vec::new())];
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.len() >= 3 && line.bytes().all(|b| b == b'=') {
                sections.push((String::new(), Vec::new()));
                continue;
            }
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let Some(cur) = sections.last_mut() else {
                continue; // never: the root section is there from the start
            };
            if let Some(t) = line.strip_prefix("MSG:") {
                cur.0 = normalize(t.trim());
                continue;
            }
            let at = |m: &str| format!("schema `{name}`, line {}: {m}: `{line}`", i + 1);
            let (ty, rest) = line
                .split_once(char::is_whitespace)
                .ok_or_else(|| at("a field needs a type and a name"))?;
            let rest = rest.trim_start();
            let end = rest
                .find(|c: char| c.is_whitespace() || c == '=' || c == '#')
                .unwrap_or(rest.len());
            let (fname, after) = rest.split_at(end);
            if after.trim_start().starts_with('=') {
                continue; // a constant
            }
            if fname.is_empty() {
                return Err(at("a field needs a name"));
            }
            let (base, arity) = match ty.find('[') {
                Some(k) if ty.ends_with(']') => {
                    let inner = &ty[k + 1..ty.len() - 1];
                    let arity = if inner.is_empty() || inner.starts_with("<=") {
                        Arity::Seq
                    } else {
                        Arity::Fixed(inner.parse().map_err(|_| at("bad array size"))?)
                    };
                    (&ty[..k], arity)
                }
                Some(_) => return Err(at("bad array type")),
                None => (ty, Arity::One),
            };
            cur.1.push((base.to_string(), fname.to_string(), arity));
        }
        let mut index: HashMap<String, usize> = HashMap::new();
        for (k, (n, _)) in sections.iter().enumerate() {
            if n.is_empty() {
                return Err(format!(
                    "schema `{name}`: a section after a `===` line has no `MSG: pkg/Type` line"
                ));
            }
            index.entry(n.clone()).or_insert(k);
        }
        let mut defs: Vec<MsgDef> = Vec::new();
        let mut extra: Vec<MsgDef> = Vec::new();
        let builtin = |n: &str| -> Option<MsgDef> {
            matches!(n, "builtin_interfaces/Time" | "builtin_interfaces/Duration").then(|| MsgDef {
                name: n.to_string(),
                fields: vec![
                    Field {
                        name: "sec".into(),
                        base: Base::Prim(Prim::I32),
                        arity: Arity::One,
                    },
                    Field {
                        name: "nanosec".into(),
                        base: Base::Prim(Prim::U32),
                        arity: Arity::One,
                    },
                ],
            })
        };
        for (tname, fields) in &sections {
            let pkg = tname.split('/').next().unwrap_or("");
            let mut out = Vec::new();
            for (ty, fname, arity) in fields {
                let base = if let Some(p) = Prim::parse(ty) {
                    Base::Prim(p)
                } else if ty == "string" || ty.starts_with("string<=") {
                    Base::Str
                } else if ty == "wstring" || ty.starts_with("wstring<=") {
                    Base::WStr
                } else {
                    let full = if ty.contains('/') {
                        normalize(ty)
                    } else if ty == "Header" {
                        "std_msgs/Header".to_string()
                    } else {
                        format!("{pkg}/{ty}")
                    };
                    let k = match index.get(&full) {
                        Some(k) => *k,
                        None => {
                            let def = builtin(&full).ok_or_else(|| {
                                format!(
                                    "schema `{name}`: type `{ty}` of `{tname}.{fname}` is not \
                                     defined in the schema text"
                                )
                            })?;
                            let k = sections.len() + extra.len();
                            index.insert(full, k);
                            extra.push(def);
                            k
                        }
                    };
                    Base::Msg(k)
                };
                out.push(Field {
                    name: fname.clone(),
                    base,
                    arity: *arity,
                });
            }
            defs.push(MsgDef {
                name: tname.clone(),
                fields: out,
            });
        }
        defs.extend(extra);
        let s = Schema { defs };
        s.check_acyclic(0, &mut Vec::new())?;
        Ok(s)
    }

    /// A type that contains itself has no finite wire size: refused.
    fn check_acyclic(&self, k: usize, stack: &mut Vec<usize>) -> Result<(), String> {
        if stack.contains(&k) {
            return Err(format!(
                "schema `{}`: type `{}` contains itself",
                self.defs[0].name, self.defs[k].name
            ));
        }
        stack.push(k);
        for f in &self.defs[k].fields {
            if let Base::Msg(j) = f.base {
                self.check_acyclic(j, stack)?;
            }
        }
        stack.pop();
        Ok(())
    }

    /// Whether the message has `header.stamp` (a `std_msgs/Header` named `header`).
    pub fn has_header_stamp(&self) -> bool {
        self.resolve("header.stamp.sec").is_ok() && self.resolve("header.stamp.nanosec").is_ok()
    }

    /// The numeric fields of the message type, as paths (arrays as `name[i]`
    /// for fixed arrays, `name[0]` for sequences), for messages naming them.
    pub fn numeric_paths(&self) -> Vec<String> {
        let mut out = Vec::new();
        self.collect_paths(0, "", &mut out);
        out
    }

    fn collect_paths(&self, k: usize, prefix: &str, out: &mut Vec<String>) {
        for f in &self.defs[k].fields {
            let p = format!("{prefix}{}", f.name);
            let p = match f.arity {
                Arity::One => p,
                Arity::Fixed(_) | Arity::Seq => format!("{p}[i]"),
            };
            match f.base {
                Base::Prim(_) => out.push(p),
                Base::Msg(j) => self.collect_paths(j, &format!("{p}."), out),
                Base::Str | Base::WStr => {}
            }
        }
    }

    /// The steps of a dotted path (`twist.twist.linear.x`, `velocity[2]`)
    /// to a numeric field: (field index, element index of an array).
    fn resolve(&self, path: &str) -> Result<Vec<(usize, Option<usize>)>, String> {
        let mut k = 0;
        let mut steps = Vec::new();
        let segs: Vec<&str> = path.split('.').collect();
        for (n, seg) in segs.iter().enumerate() {
            let (fname, idx) = match seg.split_once('[') {
                Some((a, b)) => {
                    let i = b
                        .strip_suffix(']')
                        .and_then(|x| x.parse::<usize>().ok())
                        .ok_or_else(|| format!("`{path}`: bad array index in `{seg}`"))?;
                    (a, Some(i))
                }
                None => (*seg, None),
            };
            let def = &self.defs[k];
            let Some(fi) = def.fields.iter().position(|f| f.name == fname) else {
                let names: Vec<&str> = def.fields.iter().map(|f| f.name.as_str()).collect();
                return Err(format!(
                    "`{path}`: `{}` has no field `{fname}` (fields: {})",
                    def.name,
                    names.join(", ")
                ));
            };
            let f = &def.fields[fi];
            match (f.arity, idx) {
                (Arity::One, Some(_)) => {
                    return Err(format!("`{path}`: `{fname}` is not an array"));
                }
                (Arity::Fixed(_) | Arity::Seq, None) => {
                    return Err(format!(
                        "`{path}`: `{fname}` is an array: give an element, e.g. `{fname}[0]`"
                    ));
                }
                (Arity::Fixed(len), Some(i)) if i >= len => {
                    return Err(format!(
                        "`{path}`: `{fname}` has {len} elements, index {i} is beyond it"
                    ));
                }
                _ => {}
            }
            steps.push((fi, idx));
            let last = n + 1 == segs.len();
            match (&f.base, last) {
                (Base::Prim(_), true) => return Ok(steps),
                (Base::Msg(j), false) => k = *j,
                (Base::Msg(_), true) => {
                    return Err(format!(
                        "`{path}`: `{fname}` is a message, not a number (take one of its fields)"
                    ))
                }
                (Base::Prim(_), false) => {
                    return Err(format!("`{path}`: `{fname}` is a number, it has no fields"))
                }
                (Base::Str | Base::WStr, _) => {
                    return Err(format!("`{path}`: `{fname}` is a string, not a number"))
                }
            }
        }
        Err(format!("`{path}`: empty path"))
    }
}

/// The fields wanted below one field or element.
#[derive(Debug, Clone, PartialEq)]
enum Want {
    /// A number: its slot in the output.
    Leaf(usize),
    /// Fields of a message: (field index, what is wanted of it).
    Fields(Vec<(usize, Want)>),
    /// Elements of an array: (element index, what is wanted of it).
    Elems(Vec<(usize, Want)>),
}

impl Want {
    fn insert(list: &mut Vec<(usize, Want)>, steps: &[(usize, Option<usize>)], slot: usize) {
        let Some(&(fi, idx)) = steps.first() else {
            return;
        };
        let rest = &steps[1..];
        let pos = match list.iter().position(|(i, _)| *i == fi) {
            Some(p) => p,
            None => {
                let w = match idx {
                    Some(_) => Want::Elems(Vec::new()),
                    None if rest.is_empty() => Want::Leaf(slot),
                    None => Want::Fields(Vec::new()),
                };
                list.push((fi, w));
                list.len() - 1
            }
        };
        let w = &mut list[pos].1;
        match (idx, w) {
            (Some(e), Want::Elems(elems)) => {
                let ep = match elems.iter().position(|(i, _)| *i == e) {
                    Some(p) => p,
                    None => {
                        let w = if rest.is_empty() {
                            Want::Leaf(slot)
                        } else {
                            Want::Fields(Vec::new())
                        };
                        elems.push((e, w));
                        elems.len() - 1
                    }
                };
                if let Want::Fields(f) = &mut elems[ep].1 {
                    Want::insert(f, rest, slot);
                }
            }
            (None, Want::Fields(f)) => Want::insert(f, rest, slot),
            _ => {}
        }
    }
}

/// Why a message did not decode: the field path where it failed and why.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodeError {
    pub field: String,
    pub message: String,
}

/// A schema with the numeric fields to take from each message.
#[derive(Debug, Clone)]
pub struct Plan {
    schema: Schema,
    want: Vec<(usize, Want)>,
    slots: usize,
}

impl Plan {
    /// The plan for `paths` (slot i = paths\[i\]); an error names the path.
    pub fn new(schema: Schema, paths: &[&str]) -> Result<Plan, String> {
        let mut want = Vec::new();
        for (slot, p) in paths.iter().enumerate() {
            let steps = schema.resolve(p)?;
            Want::insert(&mut want, &steps, slot);
        }
        Ok(Plan {
            schema,
            want,
            slots: paths.len(),
        })
    }

    /// Decodes one CDR message (with its encapsulation header) into `out`
    /// (length ≥ the number of paths): the value of each path, `None` for an
    /// element beyond a sequence's length in this message.
    pub fn decode(&self, data: &[u8], out: &mut [Option<f64>]) -> Result<(), DecodeError> {
        for o in out.iter_mut().take(self.slots) {
            *o = None;
        }
        let little = super::ros2::encapsulation(data).map_err(|e| DecodeError {
            field: e.field.to_string(),
            message: e.message,
        })?;
        let mut c = Cursor {
            data: &data[4..],
            pos: 0,
            little,
        };
        self.walk_msg(&mut c, 0, Some(&self.want), out, 0)
    }

    fn walk_msg(
        &self,
        c: &mut Cursor,
        k: usize,
        want: Option<&[(usize, Want)]>,
        out: &mut [Option<f64>],
        depth: usize,
    ) -> Result<(), DecodeError> {
        for (fi, f) in self.schema.defs[k].fields.iter().enumerate() {
            let w = want.and_then(|w| w.iter().find(|(i, _)| *i == fi).map(|(_, w)| w));
            self.walk_field(c, f, w, out, depth).map_err(|mut e| {
                e.field = if e.field.is_empty() {
                    f.name.clone()
                } else if e.field.starts_with('[') {
                    format!("{}{}", f.name, e.field)
                } else {
                    format!("{}.{}", f.name, e.field)
                };
                e
            })?;
        }
        Ok(())
    }

    fn walk_field(
        &self,
        c: &mut Cursor,
        f: &Field,
        want: Option<&Want>,
        out: &mut [Option<f64>],
        depth: usize,
    ) -> Result<(), DecodeError> {
        let n = match f.arity {
            Arity::One => return self.walk_value(c, &f.base, want, out, depth),
            Arity::Fixed(n) => n,
            Arity::Seq => c.u32()? as usize,
        };
        if let (Base::Prim(p), None) = (&f.base, want) {
            // Skipped in one step.
            if n > 0 {
                c.align(p.size());
                c.skip(
                    n.checked_mul(p.size())
                        .ok_or_else(|| derr("array too long"))?,
                )?;
            }
            return Ok(());
        }
        // Every element takes at least one byte: a count beyond the bytes
        // left is bad (and is not looped over).
        if n > c.left() {
            return Err(derr(format!(
                "{n} elements claimed, only {} bytes left",
                c.left()
            )));
        }
        let elems = match want {
            Some(Want::Elems(e)) => Some(e.as_slice()),
            _ => None,
        };
        for i in 0..n {
            let w = elems.and_then(|e| e.iter().find(|(j, _)| *j == i).map(|(_, w)| w));
            self.walk_value(c, &f.base, w, out, depth)
                .map_err(|mut e| {
                    e.field = if e.field.is_empty() {
                        format!("[{i}]")
                    } else {
                        format!("[{i}].{}", e.field)
                    };
                    e
                })?;
        }
        Ok(())
    }

    fn walk_value(
        &self,
        c: &mut Cursor,
        base: &Base,
        want: Option<&Want>,
        out: &mut [Option<f64>],
        depth: usize,
    ) -> Result<(), DecodeError> {
        match base {
            Base::Prim(p) => {
                let v = c.prim(*p)?;
                if let Some(Want::Leaf(slot)) = want {
                    out[*slot] = Some(v);
                }
            }
            Base::Str => {
                let n = c.u32()? as usize;
                c.skip(n)?;
            }
            Base::WStr => return Err(derr("wstring fields are not supported")),
            Base::Msg(j) => {
                if depth > 64 {
                    return Err(derr("messages nested more than 64 deep"));
                }
                let w = match want {
                    Some(Want::Fields(f)) => Some(f.as_slice()),
                    _ => None,
                };
                self.walk_msg(c, *j, w, out, depth + 1)?;
            }
        }
        Ok(())
    }
}

fn derr(message: impl Into<String>) -> DecodeError {
    DecodeError {
        field: String::new(),
        message: message.into(),
    }
}

/// A bounds-checked CDR cursor over a message body (after the 4-byte header).
struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl Cursor<'_> {
    fn left(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    fn align(&mut self, n: usize) {
        self.pos = self.pos.div_ceil(n) * n;
    }

    fn skip(&mut self, n: usize) -> Result<(), DecodeError> {
        if n > self.left() {
            return Err(derr(format!("claims {n} bytes, only {} left", self.left())));
        }
        self.pos += n;
        Ok(())
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        self.align(N);
        if self.left() < N {
            return Err(derr("the message ends inside this field"));
        }
        let mut b = [0u8; N];
        b.copy_from_slice(&self.data[self.pos..self.pos + N]);
        self.pos += N;
        if !self.little {
            b.reverse();
        }
        Ok(b)
    }

    fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.take::<4>()?))
    }

    fn prim(&mut self, p: Prim) -> Result<f64, DecodeError> {
        Ok(match p {
            Prim::Bool | Prim::U8 => f64::from(self.take::<1>()?[0]),
            Prim::I8 => f64::from(self.take::<1>()?[0] as i8),
            Prim::I16 => f64::from(i16::from_le_bytes(self.take::<2>()?)),
            Prim::U16 => f64::from(u16::from_le_bytes(self.take::<2>()?)),
            Prim::I32 => f64::from(i32::from_le_bytes(self.take::<4>()?)),
            Prim::U32 => f64::from(u32::from_le_bytes(self.take::<4>()?)),
            Prim::I64 => i64::from_le_bytes(self.take::<8>()?) as f64,
            Prim::U64 => u64::from_le_bytes(self.take::<8>()?) as f64,
            Prim::F32 => f64::from(f32::from_le_bytes(self.take::<4>()?)),
            Prim::F64 => f64::from_le_bytes(self.take::<8>()?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::ros2;
    use super::*;

    fn imu_msg() -> ros2::Imu {
        ros2::Imu {
            header: ros2::Header {
                stamp: ros2::Time {
                    sec: 7,
                    nanosec: 250_000_000,
                },
                frame_id: "imu_link".into(),
            },
            angular_velocity: ros2::Vector3 {
                x: 0.1,
                y: 0.2,
                z: 0.3,
            },
            linear_acceleration: ros2::Vector3 {
                x: 1.5,
                y: 9.75,
                z: -0.25,
            },
            orientation_covariance: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
            ..Default::default()
        }
    }

    #[test]
    fn imu_fields_by_path_equal_the_fixed_decoder() {
        let m = imu_msg();
        let s = Schema::parse(ros2::IMU_NAME, &ros2::imu_schema()).unwrap();
        assert!(s.has_header_stamp());
        let paths = [
            "header.stamp.sec",
            "header.stamp.nanosec",
            "linear_acceleration.y",
            "angular_velocity.z",
            "orientation_covariance[8]",
            "orientation.w",
        ];
        let plan = Plan::new(s, &paths).unwrap();
        let mut out = [None; 6];
        for bytes in [
            ros2::encode(&m).unwrap(),
            cdr::serialize::<_, _, cdr::CdrBe>(&m, cdr::Infinite).unwrap(),
        ] {
            plan.decode(&bytes, &mut out).unwrap();
            assert_eq!(
                out,
                [
                    Some(7.0),
                    Some(250_000_000.0),
                    Some(9.75),
                    Some(0.3),
                    Some(9.0),
                    Some(0.0)
                ]
            );
        }
    }

    #[test]
    fn sequences_strings_and_nested_types_by_hand() {
        // A JointState-like type: a header, a string sequence, float64
        // sequences; bytes laid out by hand (little endian, offsets from
        // after the 4-byte header).
        let schema =
            "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n\
            ================================================================================\n\
            MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
        let s = Schema::parse("sensor_msgs/msg/JointState", schema).unwrap();
        let mut b = vec![0u8, 1, 0, 0];
        b.extend(3i32.to_le_bytes()); // 0..4 sec
        b.extend(5u32.to_le_bytes()); // 4..8 nanosec
        b.extend(2u32.to_le_bytes()); // 8..12 frame_id length "a\0"
        b.extend(b"a\0"); // 12..14
        b.extend([0, 0]); // 14..16 pad to 4
        b.extend(2u32.to_le_bytes()); // 16..20 two names
        b.extend(3u32.to_le_bytes()); // 20..24
        b.extend(b"fl\0"); // 24..27
        b.push(0); // 27..28 pad
        b.extend(4u32.to_le_bytes()); // 28..32
        b.extend(b"rrr\0"); // 32..36
        b.extend(1u32.to_le_bytes()); // 36..40 one position
        b.extend(1.25f64.to_le_bytes()); // 40..48 (8-aligned)
        b.extend(3u32.to_le_bytes()); // 48..52 three velocities
        b.extend([0; 4]); // 52..56 pad to 8
        for v in [10.0f64, 20.0, 30.0] {
            b.extend(v.to_le_bytes()); // 56..80
        }
        let plan = Plan::new(
            s.clone(),
            &[
                "velocity[2]",
                "position[0]",
                "velocity[3]",
                "header.stamp.nanosec",
            ],
        )
        .unwrap();
        let mut out = [None; 4];
        plan.decode(&b, &mut out).unwrap();
        assert_eq!(out, [Some(30.0), Some(1.25), None, Some(5.0)]);
        // Cut inside the velocities: the error names the element.
        let e = plan.decode(&b[..b.len() - 4], &mut out).unwrap_err();
        assert_eq!(e.field, "velocity[2]", "{e:?}");
        // A sequence count beyond the bytes left is an error, not a loop.
        let mut bad = b.clone();
        bad[4 + 16..4 + 20].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = plan.decode(&bad, &mut out).unwrap_err();
        assert_eq!(e.field, "name", "{e:?}");
    }

    #[test]
    fn paths_are_checked_against_the_schema() {
        let s = Schema::parse(ros2::IMU_NAME, &ros2::imu_schema()).unwrap();
        for (p, needle) in [
            ("linear_acceleration.w", "has no field `w`"),
            ("linear_acceleration", "is a message"),
            ("orientation_covariance", "is an array"),
            ("orientation_covariance[9]", "9 elements"),
            ("header.frame_id", "is a string"),
            ("angular_velocity.x[0]", "is not an array"),
        ] {
            let e = Plan::new(s.clone(), &[p]).unwrap_err();
            assert!(e.contains(needle), "{p}: {e}");
        }
        assert!(s
            .numeric_paths()
            .contains(&"linear_acceleration.x".to_string()));
    }

    #[test]
    fn schema_errors() {
        let e = Schema::parse("a/msg/B", "pkg/Missing m\n").unwrap_err();
        assert!(e.contains("not defined"), "{e}");
        let e = Schema::parse("a/msg/B", "B self\n").unwrap_err();
        assert!(e.contains("contains itself"), "{e}");
        // Constants and comments are not fields; defaults are ignored.
        let s = Schema::parse("a/msg/B", "# c\nint8 K=-1\nint8 L = 2\nfloat64 x 0 # d\n").unwrap();
        assert_eq!(s.numeric_paths(), vec!["x".to_string()]);
        // builtin_interfaces/Time is known without its section.
        let s = Schema::parse("a/msg/B", "builtin_interfaces/Time t\n").unwrap();
        assert_eq!(s.numeric_paths(), vec!["t.sec", "t.nanosec"]);
    }
}
