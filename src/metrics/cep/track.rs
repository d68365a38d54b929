//! The trajectory [`super::evaluate_track`] scores, read point by point.
//!
//! Why: scoring an estimate used to copy its rows into a vector of
//! [`TrackPoint`]s first, as long as the rows themselves, beside them; on a
//! long log that copy was the largest block of the whole run. [`RowTrack`]
//! makes each point from its row when it is read instead, with the same
//! expressions as [`TrackPoint::from_estimates`], so the scores are the same
//! bits either way.
use super::{estimate_frame_heading, TrackPoint};
use crate::trajectory::StateRow;

/// A trajectory in ascending time, read by index.
pub trait Track {
    /// Number of points.
    fn len(&self) -> usize;
    /// Whether it has no point.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Time of point `i`, s (`i < len()`).
    fn t(&self, i: usize) -> f64;
    /// Point `i` (`i < len()`).
    fn point(&self, i: usize) -> TrackPoint;
    /// The first index whose time is above `s` (`len()` when none is):
    /// `partition_point(|p| p.t <= s)` over the times, which ascend.
    fn first_after(&self, s: f64) -> usize {
        let (mut lo, mut hi) = (0, self.len());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if self.t(mid) <= s {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

impl Track for [TrackPoint] {
    fn len(&self) -> usize {
        <[TrackPoint]>::len(self)
    }
    fn t(&self, i: usize) -> f64 {
        self[i].t
    }
    fn point(&self, i: usize) -> TrackPoint {
        self[i]
    }
    fn first_after(&self, s: f64) -> usize {
        self.partition_point(|q| q.t <= s)
    }
}

/// What a row must give to be scored: the fields
/// [`TrackPoint::from_estimates`] reads of an estimator row.
pub trait RowFields {
    /// The estimator row with these fields (the others 0).
    fn fields(&self) -> StateRow;
}

impl RowFields for StateRow {
    fn fields(&self) -> StateRow {
        *self
    }
}

/// The fields of an estimator row that scoring reads (time, position and
/// its 1-σ, velocities, yaw rate and yaw): 9 of its 16 numbers, for a
/// caller that holds the rows only to score them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoredRow {
    pub t: f64,
    pub lat: f64,
    pub lon: f64,
    pub sd_x: f64,
    pub sd_y: f64,
    pub vx: f64,
    pub vy: f64,
    pub yaw_rate: f64,
    pub yaw: f64,
}

impl ScoredRow {
    /// The scored fields of `r`.
    pub fn of(r: &StateRow) -> Self {
        ScoredRow {
            t: r.t,
            lat: r.lat,
            lon: r.lon,
            sd_x: r.sd_x,
            sd_y: r.sd_y,
            vx: r.vx,
            vy: r.vy,
            yaw_rate: r.yaw_rate,
            yaw: r.yaw,
        }
    }

    /// `rows` as scored rows, in their order; `rows`' memory handed back
    /// from its end every `block` rows as they are taken, so the two are
    /// not both held whole.
    pub fn of_rows(mut rows: Vec<StateRow>, block: usize) -> Vec<ScoredRow> {
        let mut out = Vec::with_capacity(rows.len());
        while !rows.is_empty() {
            let keep = rows.len().saturating_sub(block.max(1));
            out.extend(rows.drain(keep..).rev().map(|r| ScoredRow::of(&r)));
            rows.shrink_to_fit();
        }
        out.reverse();
        out
    }
}

impl RowFields for ScoredRow {
    fn fields(&self) -> StateRow {
        StateRow {
            t: self.t,
            lat: self.lat,
            lon: self.lon,
            sd_x: self.sd_x,
            sd_y: self.sd_y,
            vx: self.vx,
            vy: self.vy,
            yaw_rate: self.yaw_rate,
            yaw: self.yaw,
            ..StateRow::default()
        }
    }
}

/// Estimator rows read as the points [`TrackPoint::from_estimates`] makes
/// of them, one at a time, without a copy of the rows.
#[derive(Debug, Clone, Copy)]
pub struct RowTrack<'a, R = StateRow> {
    rows: &'a [R],
    /// sin and cos of the heading of the Local frame the rows are in.
    sin_cos: (f64, f64),
}

impl<'a> RowTrack<'a, StateRow> {
    /// The rows in the Local frame of initial heading `heading0` (rad ENU;
    /// `None`: fitted from the rows, [`estimate_frame_heading`]).
    pub fn new(rows: &'a [StateRow], heading0: Option<f64>) -> Self {
        let h = heading0
            .or_else(|| estimate_frame_heading(rows))
            .unwrap_or(0.0);
        RowTrack::with_heading(rows, h)
    }
}

impl<'a, R: RowFields> RowTrack<'a, R> {
    /// The rows in the Local frame of initial heading `heading0`, rad ENU.
    pub fn with_heading(rows: &'a [R], heading0: f64) -> Self {
        RowTrack {
            rows,
            sin_cos: heading0.sin_cos(),
        }
    }
}

impl<R: RowFields> Track for RowTrack<'_, R> {
    fn len(&self) -> usize {
        self.rows.len()
    }
    fn t(&self, i: usize) -> f64 {
        self.rows[i].fields().t
    }
    fn point(&self, i: usize) -> TrackPoint {
        row_point(&self.rows[i].fields(), self.sin_cos)
    }
}

/// Rows of a long log's run, spilled to a temporary file
/// ([`crate::estimator::SpilledRows`]), read as a [`Track`] a block at a
/// time, each moved by `at` (to the reference's point) as it is read: the
/// points [`RowTrack`] makes of the same rows, bit for bit, without the
/// rows (or their scored fields) held. Scoring reads a trajectory forward
/// (its searches start from the last one's answer), so two blocks in
/// memory serve it.
pub struct SpilledTrack<'a, F> {
    rows: &'a crate::spill::Spilled<StateRow>,
    at: F,
    sin_cos: (f64, f64),
    /// The first and the last row's times, s (read by every search).
    ends: (f64, f64),
    /// The two blocks read last: (first row index, rows).
    blocks: std::cell::RefCell<[(usize, Vec<StateRow>); 2]>,
    /// The last answer of [`Track::first_after`].
    hint: std::cell::Cell<usize>,
    /// The first read error; [`SpilledTrack::finish`] returns it.
    failed: std::cell::RefCell<Option<crate::error::Error>>,
}

/// Rows per block of a [`SpilledTrack`].
const TRACK_BLOCK: usize = crate::spill::READ_BLOCK_RECORDS;

impl<'a, F: Fn(&StateRow) -> StateRow> SpilledTrack<'a, F> {
    /// The rows in the Local frame of initial heading `heading0` (rad ENU),
    /// each moved by `at`.
    pub fn new(
        rows: &'a crate::spill::Spilled<StateRow>,
        heading0: f64,
        at: F,
    ) -> crate::error::Result<Self> {
        let n = rows.len();
        let mut ends = Vec::new();
        if n > 0 {
            rows.block_in_time_order(0, 1, &mut ends)?;
            rows.block_in_time_order(n - 1, 1, &mut ends)?;
        }
        Ok(SpilledTrack {
            rows,
            at,
            sin_cos: heading0.sin_cos(),
            ends: (
                ends.first().map_or(0.0, |r| r.t),
                ends.last().map_or(0.0, |r| r.t),
            ),
            blocks: std::cell::RefCell::new([(usize::MAX, Vec::new()), (usize::MAX, Vec::new())]),
            hint: std::cell::Cell::new(0),
            failed: std::cell::RefCell::new(None),
        })
    }

    /// Row `i` (a default row after a read error).
    fn row(&self, i: usize) -> StateRow {
        let first = i - i % TRACK_BLOCK;
        let mut blocks = self.blocks.borrow_mut();
        if blocks[0].0 != first {
            if blocks[1].0 == first {
                blocks.swap(0, 1);
            } else {
                blocks.swap(0, 1);
                let k = TRACK_BLOCK.min(self.rows.len() - first);
                let b = &mut blocks[0];
                b.1.clear();
                b.0 = first;
                if let Err(e) = self.rows.block_in_time_order(first, k, &mut b.1) {
                    b.0 = usize::MAX;
                    self.failed.borrow_mut().get_or_insert(e);
                    return StateRow::default();
                }
            }
        }
        blocks[0].1.get(i - first).copied().unwrap_or_default()
    }

    /// The first read error of the scoring, if any.
    pub fn finish(self) -> crate::error::Result<()> {
        match self.failed.into_inner() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl<F: Fn(&StateRow) -> StateRow> Track for SpilledTrack<'_, F> {
    fn len(&self) -> usize {
        self.rows.len()
    }
    fn t(&self, i: usize) -> f64 {
        if i == 0 {
            self.ends.0
        } else if i + 1 == self.rows.len() {
            self.ends.1
        } else {
            self.row(i).t
        }
    }
    fn point(&self, i: usize) -> TrackPoint {
        row_point(&(self.at)(&self.row(i)), self.sin_cos)
    }
    /// The same index as the default's search, found from the last
    /// answer: back by a binary search when `s` is before it, else
    /// forward by doubling steps, then a binary search.
    fn first_after(&self, s: f64) -> usize {
        let n = self.len();
        let below = |i: usize| self.t(i) <= s;
        let h = self.hint.get().min(n);
        let (mut lo, mut hi) = if h > 0 && !below(h - 1) {
            (0, h - 1)
        } else {
            let (mut lo, mut step) = (h, 1);
            loop {
                let probe = lo + step - 1;
                if probe >= n {
                    break (lo, n);
                }
                if below(probe) {
                    lo = probe + 1;
                    step *= 2;
                } else {
                    break (lo, probe);
                }
            }
        };
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if below(mid) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        self.hint.set(lo);
        lo
    }
}

/// The point of one estimator row in a Local frame of heading sin, cos `(s, c)`:
/// its position covariance rotated into East-North.
pub(super) fn row_point(r: &StateRow, (s, c): (f64, f64)) -> TrackPoint {
    let cov_en = (r.sd_x > 0.0 && r.sd_y > 0.0).then(|| {
        // P_en = R diag(sx², sy²) Rᵀ with R = Local → ENU.
        let (a, b) = (r.sd_x * r.sd_x, r.sd_y * r.sd_y);
        [
            c * c * a + s * s * b,
            s * c * (a - b),
            s * s * a + c * c * b,
        ]
    });
    TrackPoint {
        t: r.t,
        lat: r.lat,
        lon: r.lon,
        cov_en,
        vx: Some(r.vx),
        vy: Some(r.vy),
        yaw_rate: Some(r.yaw_rate),
        yaw: Some(r.yaw),
    }
}

#[cfg(test)]
mod tests {
    use super::super::{evaluate, evaluate_track, CepOptions};
    use super::*;
    use crate::geo::LocalFrame;
    use crate::log::RefSample;

    /// A row at time `t` at (x, y) of the Local frame `f`, with its
    /// latitude and longitude.
    fn row_on(f: &LocalFrame, t: f64, x: f64, y: f64) -> StateRow {
        let (lat, lon) = f.to_geodetic(x, y);
        StateRow {
            t,
            x,
            y,
            lat,
            lon,
            ..StateRow::default()
        }
    }

    /// A reference sample at time `t` at (x, y) of the Local frame `f`.
    fn ref_on(f: &LocalFrame, t: f64, x: f64, y: f64) -> RefSample {
        let (lat, lon) = f.to_geodetic(x, y);
        RefSample::at(t, lat, lon)
    }

    /// Rows on a wavy track with a gap, and a reference beside them at other
    /// stamps: scored as rows read in place and as the copied points, the
    /// same bits, with the time offset fixed and searched.
    #[test]
    fn rows_read_in_place_score_as_their_copied_points() {
        let f = LocalFrame::new(59.65, 17.93, 0.0, 0.4);
        let rows: Vec<StateRow> = (0..400)
            .filter(|i| !(200..230).contains(i))
            .map(|i| {
                let t = 0.01 * i as f64 + 0.003;
                StateRow {
                    vx: 3.0 + 0.1 * t,
                    vy: 0.05 * t,
                    yaw: 10.0 * t,
                    yaw_rate: 0.2,
                    sd_x: if i % 7 == 0 {
                        0.0
                    } else {
                        0.5 + 0.001 * i as f64
                    },
                    sd_y: 0.3,
                    ..row_on(&f, t, 3.0 * t, (0.7 * t).sin())
                }
            })
            .collect();
        let refs: Vec<RefSample> = (0..80)
            .map(|i| {
                let t = 0.05 * i as f64;
                RefSample {
                    vx: Some(3.0),
                    vy: Some(0.0),
                    yaw: Some(9.0 * t),
                    yaw_rate: Some(0.21),
                    ..ref_on(&f, t, 3.0 * t + 0.2, (0.7 * t).sin() - 0.1)
                }
            })
            .collect();
        for heading0 in [Some(0.4), None] {
            for estimate_offset in [false, true] {
                let opts = CepOptions {
                    vx: true,
                    vy: true,
                    yaw: true,
                    yaw_rate: true,
                    beta: true,
                    estimate_offset,
                    ..CepOptions::default()
                };
                let copied = evaluate(&TrackPoint::from_estimates(&rows, heading0), &refs, &opts);
                let in_place = evaluate_track(&RowTrack::new(&rows, heading0), &refs, &opts);
                let (a, b) = (copied.unwrap(), in_place.unwrap());
                assert_eq!(format!("{a:?}"), format!("{b:?}"));
                if let Some(h) = heading0 {
                    let scored = ScoredRow::of_rows(rows.clone(), 7);
                    let c = evaluate_track(&RowTrack::with_heading(&scored, h), &refs, &opts);
                    assert_eq!(format!("{a:?}"), format!("{:?}", c.unwrap()));
                }
                assert!(a.accuracy.n > 40);
            }
        }
    }

    /// Rows spilled to a file the last first, read back as a
    /// [`SpilledTrack`] (over several blocks, with a gap), score as the
    /// held rows do, the same bits, with the time offset fixed and
    /// searched; its searches give the default's index for times in any
    /// order.
    #[test]
    fn spilled_rows_score_as_the_held_rows() {
        let f = LocalFrame::new(59.65, 17.93, 0.0, 0.4);
        let rows: Vec<StateRow> = (0..3 * TRACK_BLOCK + 77)
            .filter(|i| !(5000..5030).contains(i))
            .map(|i| {
                let t = 0.01 * i as f64 + 0.003;
                StateRow {
                    vx: 3.0 + 0.01 * t,
                    vy: 0.005 * t,
                    yaw: t,
                    yaw_rate: 0.02,
                    sd_x: 0.5 + 1e-5 * i as f64,
                    sd_y: 0.3,
                    ..row_on(&f, t, 3.0 * t, (0.07 * t).sin() * 20.0)
                }
            })
            .collect();
        let end = rows.last().unwrap().t;
        let refs: Vec<RefSample> = (0..(end / 0.05) as usize + 3)
            .map(|i| {
                let t = 0.05 * i as f64;
                RefSample {
                    vx: Some(3.0),
                    yaw: Some(0.9 * t),
                    yaw_rate: Some(0.021),
                    ..ref_on(&f, t, 3.0 * t + 0.2, (0.07 * t).sin() * 20.0 - 0.1)
                }
            })
            .collect();
        let mut w = crate::spill::SpillWriter::new(16, rows.len()).expect("a temporary file");
        for r in rows.iter().rev() {
            w.push(r);
        }
        let spilled = crate::spill::Spilled::last_first(w.finish().expect("written").into_file());
        for estimate_offset in [false, true] {
            let opts = CepOptions {
                vx: true,
                yaw: true,
                yaw_rate: true,
                estimate_offset,
                ..CepOptions::default()
            };
            let held = evaluate_track(&RowTrack::with_heading(&rows, 0.4), &refs, &opts).unwrap();
            let track = SpilledTrack::new(&spilled, 0.4, |r| *r).expect("read");
            let got = evaluate_track(&track, &refs, &opts).unwrap();
            track.finish().expect("no read error");
            assert_eq!(format!("{held:?}"), format!("{got:?}"));
            assert!(held.accuracy.n > 1000);
        }
        let track = SpilledTrack::new(&spilled, 0.4, |r| *r).expect("read");
        for s in [
            -1.0, 0.003, 50.0, 49.995, 12.3, 123.0, end, 1e9, 0.0, 80.013, 80.013,
        ] {
            let want = rows.partition_point(|r| r.t <= s);
            assert_eq!(track.first_after(s), want, "t = {s}");
        }
    }
}
