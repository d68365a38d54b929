//! The per-stream row parsers: a data row's cells to a sample, with the
//! mapping's columns, units and range checks.

use super::*;

impl Row<'_> {
    pub(super) fn bad(&self, col: Col, message: String) -> Error {
        Error::BadCell {
            path: self.info.path.clone(),
            line: self.line,
            column: self.info.headers[col.idx].clone(),
            message,
        }
    }

    /// The cell of `col` converted, if it is a plain decimal that
    /// [`parse_decimal`] takes (so it has no spaces to trim); None sends
    /// it to [`Row::cell_slow`]. Inlined into every parser: the
    /// `Result`s of the other paths cost more than the parsing.
    #[inline(always)]
    pub(super) fn fast(&self, col: Col) -> Option<f64> {
        let &(a, b) = self.cells.get(col.idx)?;
        let v = parse_decimal(self.data.get(a..b)?)?;
        Some(v * col.scale + col.offset)
    }

    /// The cell of `col` when [`Row::fast`] declines it (spaces, empty,
    /// not a plain decimal), converted; None when the cell is empty.
    #[cold]
    #[inline(never)]
    pub(super) fn cell_slow(&self, col: Col) -> Result<Option<f64>> {
        let raw = match self.cells.get(col.idx) {
            Some(&(a, b)) => self.data.get(a..b).unwrap_or(b""),
            None => b"",
        };
        let raw = raw.trim_ascii();
        if raw.is_empty() {
            return Ok(None);
        }
        let v = match parse_decimal(raw) {
            Some(v) => v,
            None => {
                let text = std::str::from_utf8(raw)
                    .map_err(|_| self.bad(col, "not valid UTF-8".into()))?;
                let v: f64 = text
                    .parse()
                    .map_err(|_| self.bad(col, format!("`{text}` is not a number")))?;
                if !v.is_finite() {
                    return Err(self.bad(col, format!("`{text}` is not a finite number")));
                }
                v
            }
        };
        Ok(Some(v * col.scale + col.offset))
    }

    /// A required cell.
    #[inline(always)]
    pub(super) fn get(&self, col: Col) -> Result<f64> {
        match self.fast(col) {
            Some(v) => Ok(v),
            None => self.get_slow(col),
        }
    }

    /// [`Row::get`] off the fast path.
    #[cold]
    #[inline(never)]
    pub(super) fn get_slow(&self, col: Col) -> Result<f64> {
        self.cell_slow(col)?
            .ok_or_else(|| self.bad(col, "empty cell".into()))
    }

    /// An optional cell: None when the column is absent or the cell empty.
    #[inline(always)]
    pub(super) fn opt(&self, col: Option<Col>) -> Result<Option<f64>> {
        match col {
            None => Ok(None),
            Some(c) => match self.fast(c) {
                Some(v) => Ok(Some(v)),
                None => self.cell_slow(c),
            },
        }
    }

    /// A required cell whose value must lie in `[lo, hi]`.
    pub(super) fn get_in(&self, col: Col, lo: f64, hi: f64, what: &str) -> Result<f64> {
        let v = self.get(col)?;
        if !(lo..=hi).contains(&v) {
            return Err(self.bad(col, format!("{what} {v} outside [{lo}, {hi}]")));
        }
        Ok(v)
    }
}

/// Adds the skipped-row count of a stream to the log.
pub(super) fn note_bad<I, T>(log: &mut Log<I>, name: &str, file: &str, rows: &Rows<T>) {
    note_bad_count(log, name, file, rows.bad, rows.first_bad.as_deref());
}

/// [`note_bad`] of `bad` rows skipped, the first with `first_bad`.
pub(super) fn note_bad_count<I>(
    log: &mut Log<I>,
    name: &str,
    file: &str,
    bad: u64,
    first_bad: Option<&str>,
) {
    if bad > 0 {
        log.bad_rows.insert(name.to_string(), bad);
        log.warnings.push(format!(
            "{file}: skipped {bad} bad row(s) (first: {})",
            first_bad.unwrap_or("?")
        ));
    }
}

/// The IMU stream, each sample kept as an `I` ([`crate::log::ImuReading`]).
pub(super) fn read_imu<I: crate::log::ImuReading>(
    input: CsvInput,
    m: &Mapping,
    skip: bool,
) -> Result<Rows<I>> {
    let mut p = imu_parser(&input, m)?;
    input.rows(skip, move |r| p(r).map(I::from), |s| s.t())
}

pub(super) fn imu_parser(
    input: &CsvInput,
    m: &Mapping,
) -> Result<impl FnMut(&Row) -> Result<ImuSample> + 'static> {
    let t = input.require(m, "t")?;
    let ay = input.require(m, "ay")?;
    let gz = input.require(m, "gz")?;
    let ax = input.find(m, "ax")?;
    let az = input.find(m, "az")?;
    let gx = input.find(m, "gx")?;
    let gy = input.find(m, "gy")?;
    Ok(move |r: &Row| {
        Ok(ImuSample {
            t: r.get(t)?,
            ax: r.opt(ax)?,
            ay: r.get(ay)?,
            az: r.opt(az)?,
            gx: r.opt(gx)?,
            gy: r.opt(gy)?,
            gz: r.get(gz)?,
        })
    })
}

pub(super) const WHEEL_W: [&str; 4] = ["w_fl", "w_fr", "w_rl", "w_rr"];
pub(super) const WHEEL_V: [&str; 4] = ["v_fl", "v_fr", "v_rl", "v_rr"];

pub(super) fn all4(c: &[Option<Col>; 4]) -> Option<[Col; 4]> {
    Some([c[0]?, c[1]?, c[2]?, c[3]?])
}

pub(super) fn find4(input: &CsvInput, m: &Mapping, names: [&str; 4]) -> Result<[Option<Col>; 4]> {
    Ok([
        input.find(m, names[0])?,
        input.find(m, names[1])?,
        input.find(m, names[2])?,
        input.find(m, names[3])?,
    ])
}

pub(super) fn read_wheels(
    input: CsvInput,
    m: &Mapping,
    skip: bool,
    warnings: &mut Vec<String>,
) -> Result<(WheelUnit, Rows<WheelSample>)> {
    let (unit, p) = wheels_parser(&input, m, warnings)?;
    let rows = input.rows(skip, p, |s| s.t)?;
    Ok((unit, rows))
}

pub(super) type WheelsParser = (WheelUnit, Box<dyn FnMut(&Row) -> Result<WheelSample>>);

pub(super) fn wheels_parser(
    input: &CsvInput,
    m: &Mapping,
    warnings: &mut Vec<String>,
) -> Result<WheelsParser> {
    let t = input.require(m, "t")?;
    let w = find4(input, m, WHEEL_W)?;
    let v = find4(input, m, WHEEL_V)?;
    let (unit, cols) = match (all4(&w), all4(&v)) {
        (Some(w), v) => {
            if v.is_some() {
                warnings.push(format!(
                    "{}: both w_* and v_* columns; using w_* (rad/s)",
                    input.info.path.display()
                ));
            }
            (WheelUnit::AngularRadPerS, w)
        }
        (None, Some(v)) => (WheelUnit::LinearMPerS, v),
        (None, None) => {
            let nw = w.iter().flatten().count();
            let nv = v.iter().flatten().count();
            let column = if nw == 0 && nv == 0 {
                "w_fl, w_fr, w_rl, w_rr` (or `v_fl, v_fr, v_rl, v_rr".to_string()
            } else {
                let (set, names) = if nw >= nv {
                    (&w, WHEEL_W)
                } else {
                    (&v, WHEEL_V)
                };
                let i = set.iter().position(Option::is_none).unwrap_or(0);
                names[i].to_string()
            };
            return Err(Error::MissingColumn {
                path: input.info.path.clone(),
                column,
                found: input.info.headers.clone(),
            });
        }
    };
    Ok((
        unit,
        Box::new(move |r: &Row| {
            Ok(WheelSample {
                t: r.get(t)?,
                speed: [
                    r.get(cols[0])?,
                    r.get(cols[1])?,
                    r.get(cols[2])?,
                    r.get(cols[3])?,
                ],
            })
        }),
    ))
}

pub(super) fn read_steering(
    input: CsvInput,
    m: &Mapping,
    skip: bool,
    warnings: &mut Vec<String>,
) -> Result<Rows<SteeringSample>> {
    let p = steering_parser(&input, m, warnings)?;
    input.rows(skip, p, |s| s.t)
}

pub(super) fn steering_parser(
    input: &CsvInput,
    m: &Mapping,
    warnings: &mut Vec<String>,
) -> Result<Parser<SteeringSample>> {
    let t = input.require(m, "t")?;
    let d = find4(input, m, ["d_fl", "d_fr", "d_rl", "d_rr"])?;
    let sw = input.find(m, "sw")?;
    match (d[0], d[1], sw) {
        (Some(fl), Some(fr), sw) => {
            if sw.is_some() {
                warnings.push(format!(
                    "{}: both d_* and sw columns; using the road-wheel angles d_*",
                    input.info.path.display()
                ));
            }
            let (rl, rr) = (d[2], d[3]);
            Ok(Box::new(move |r: &Row| {
                let rear = |c: Option<Col>| c.map_or(Ok(0.0), |c| r.get(c));
                Ok(SteeringSample {
                    t: r.get(t)?,
                    angle: SteerAngle::RoadWheels([r.get(fl)?, r.get(fr)?, rear(rl)?, rear(rr)?]),
                })
            }))
        }
        (_, _, Some(sw)) => Ok(Box::new(move |r: &Row| {
            Ok(SteeringSample {
                t: r.get(t)?,
                angle: SteerAngle::SteeringWheel(r.get(sw)?),
            })
        })),
        (fl, _, None) => Err(Error::MissingColumn {
            path: input.info.path.clone(),
            found: input.info.headers.clone(),
            column: if fl.is_some() {
                "d_fr".into()
            } else if d[1].is_some() {
                "d_fl".into()
            } else {
                "d_fl, d_fr, d_rl, d_rr` (or `sw".into()
            },
        }),
    }
}

pub(super) fn read_gps(input: CsvInput, m: &Mapping, skip: bool) -> Result<Rows<GpsFix>> {
    let p = gps_parser(&input, m)?;
    input.rows(skip, p, |s| s.t)
}

pub(super) fn gps_parser(
    input: &CsvInput,
    m: &Mapping,
) -> Result<impl FnMut(&Row) -> Result<GpsFix> + 'static> {
    let t = input.require(m, "t")?;
    let lat = input.require(m, "lat")?;
    let lon = input.require(m, "lon")?;
    let alt = input.find(m, "alt")?;
    let course = input.find(m, "course")?;
    let speed = input.find(m, "speed")?;
    let hacc = input.find(m, "hacc")?;
    Ok(move |r: &Row| {
        let hacc = match (hacc, r.opt(hacc)?) {
            (Some(c), Some(h)) if h < 0.0 => {
                return Err(r.bad(c, format!("accuracy {h} is negative")))
            }
            (_, h) => h,
        };
        Ok(GpsFix {
            t: r.get(t)?,
            lat: r.get_in(lat, -90.0, 90.0, "latitude")?,
            lon: r.get_in(lon, -180.0, 180.0, "longitude")?,
            alt: r.opt(alt)?,
            course: r.opt(course)?,
            speed: r.opt(speed)?,
            hacc,
        })
    })
}

pub(super) fn read_road(input: CsvInput, m: &Mapping, skip: bool) -> Result<Rows<RoadSample>> {
    let p = road_parser(&input, m)?;
    input.rows(skip, p, |s| s.t)
}

pub(super) fn road_parser(
    input: &CsvInput,
    m: &Mapping,
) -> Result<impl FnMut(&Row) -> Result<RoadSample> + 'static> {
    let t = input.require(m, "t")?;
    let bank = input.require(m, "bank")?;
    let slope = input.require(m, "slope")?;
    Ok(move |r: &Row| {
        Ok(RoadSample {
            t: r.get(t)?,
            bank: r.get(bank)?,
            slope: r.get(slope)?,
        })
    })
}

pub(super) fn read_truth(input: CsvInput, m: &Mapping, skip: bool) -> Result<Rows<RefSample>> {
    let p = truth_parser(&input, m)?;
    input.rows(skip, p, |s| s.t)
}

pub(super) fn truth_parser(
    input: &CsvInput,
    m: &Mapping,
) -> Result<impl FnMut(&Row) -> Result<RefSample> + 'static> {
    let t = input.require(m, "t")?;
    let lat = input.require(m, "lat")?;
    let lon = input.require(m, "lon")?;
    let alt = input.find(m, "alt")?;
    let vx = input.find(m, "vx")?;
    let vy = input.find(m, "vy")?;
    let yaw = input.find(m, "yaw")?;
    let yaw_rate = input.find(m, "yaw_rate")?;
    Ok(move |r: &Row| {
        Ok(RefSample {
            t: r.get(t)?,
            lat: r.get_in(lat, -90.0, 90.0, "latitude")?,
            lon: r.get_in(lon, -180.0, 180.0, "longitude")?,
            alt: r.opt(alt)?,
            vx: r.opt(vx)?,
            vy: r.opt(vy)?,
            yaw: r.opt(yaw)?,
            yaw_rate: r.opt(yaw_rate)?,
        })
    })
}
