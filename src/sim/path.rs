//! Manoeuvre paths: the reference line the simulated driver follows.
//!
//! A path is a chain of pieces given by their curvature along the arc
//! length s: clothoids (curvature linear in s, straights and arcs being the
//! special cases) and slalom pieces (heading θ(s) = θ̂ sin(π s / D), so the
//! line weaves from the centre line to 2a and back, a = θ̂ D / π, passing
//! cones placed every D metres at a lateral offset a alternately on the left
//! and the right). The chain is integrated once on a uniform grid of
//! [`DS_M`] metres (each step the chord of an arc of the mid-step
//! curvature) into [`PathPoint`]s, in the
//! ENU plane of the log's origin, starting at (0, 0) with heading ψ0.
//!
//! A speed profile is attached to the grid: the cruise speed, capped by a
//! lateral-acceleration limit `v ≤ √(a_y,max / |κ|)`, then made reachable by a
//! backward pass (braking limit) and a forward pass (driving limit) from
//! standstill at both ends. The driver model in `dynamics` follows it.
use std::f64::consts::PI;

/// Grid step of a sampled path, m.
pub const DS_M: f64 = 0.1;

/// One piece of a path, defined by its curvature along its length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Piece {
    /// Curvature changing linearly from `k0` to `k1` (1/m, + = left) over `len_m` metres.
    /// `k0 = k1 = 0` is a straight, `k0 = k1 ≠ 0` an arc.
    Clothoid { len_m: f64, k0: f64, k1: f64 },
    /// Slalom: heading θ(s) = θ̂ sin(π s / D) over `half_periods` × D metres;
    /// `offset_m` = a = θ̂ D / π is how far the line passes from each cone, m;
    /// `spacing_m` = D is the cone spacing, m. An even number of half
    /// periods ends on the entry line and heading.
    Slalom {
        spacing_m: f64,
        offset_m: f64,
        half_periods: u32,
    },
}

impl Piece {
    /// A straight of `len` m.
    pub fn straight(len: f64) -> Self {
        Piece::Clothoid {
            len_m: len,
            k0: 0.0,
            k1: 0.0,
        }
    }

    /// Length, m.
    pub fn len(&self) -> f64 {
        match *self {
            Piece::Clothoid { len_m, .. } => len_m,
            Piece::Slalom {
                spacing_m,
                half_periods,
                ..
            } => spacing_m * half_periods as f64,
        }
    }

    /// Curvature at `s` metres into the piece, 1/m.
    pub fn curvature(&self, s: f64) -> f64 {
        match *self {
            Piece::Clothoid { len_m, k0, k1 } => {
                if len_m <= 0.0 {
                    k1
                } else {
                    k0 + (k1 - k0) * (s / len_m).clamp(0.0, 1.0)
                }
            }
            Piece::Slalom {
                spacing_m,
                offset_m,
                ..
            } => {
                // θ̂ = a π / D; κ = dθ/ds = θ̂ (π / D) cos(π s / D).
                let w = PI / spacing_m;
                offset_m * w * w * (w * s).cos()
            }
        }
    }
}

/// A turn of `angle` rad (+ = left) on radius `radius` m, entered and left
/// through clothoids of `transition` m each (the arc is shortened so that the
/// whole turn still changes the heading by `angle`).
pub fn turn(angle: f64, radius: f64, transition: f64) -> Vec<Piece> {
    let k = angle.signum() / radius;
    // Each clothoid turns by k·Lc/2; the arc does the rest.
    let mut lc = transition.max(0.0);
    let mut arc = angle.abs() * radius - lc;
    if arc < 0.0 {
        lc = angle.abs() * radius;
        arc = 0.0;
    }
    vec![
        Piece::Clothoid {
            len_m: lc,
            k0: 0.0,
            k1: k,
        },
        Piece::Clothoid {
            len_m: arc,
            k0: k,
            k1: k,
        },
        Piece::Clothoid {
            len_m: lc,
            k0: k,
            k1: 0.0,
        },
    ]
}

/// One grid point of a sampled path.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathPoint {
    /// East, m (ENU at the log's origin).
    pub x: f64,
    /// North, m.
    pub y: f64,
    /// Heading, rad, ENU counter-clockwise from east (unwrapped).
    pub theta: f64,
    /// Curvature, 1/m, + = left.
    pub kappa: f64,
    /// Speed profile, m/s.
    pub v: f64,
}

/// Limits of the speed profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimits {
    /// Cruise speed, m/s.
    pub cruise_m_s: f64,
    /// Largest lateral acceleration, m/s².
    pub max_lat_acc_m_s2: f64,
    /// Driving acceleration, m/s².
    pub accel_m_s2: f64,
    /// Braking deceleration (positive), m/s².
    pub decel_m_s2: f64,
}

/// A path sampled every [`DS_M`] metres, with its speed profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Grid points; point i is at arc length i · [`DS_M`].
    pub pts: Vec<PathPoint>,
}

impl Path {
    /// Integrates `pieces` from (0, 0) with heading `heading0` (rad, ENU).
    pub fn new(pieces: &[Piece], heading0: f64, limits: &SpeedLimits) -> Self {
        let total: f64 = pieces.iter().map(|p| p.len().max(0.0)).sum();
        let n = ((total / DS_M).ceil() as usize).max(1);
        let mut starts = Vec::with_capacity(pieces.len());
        let mut acc = 0.0;
        for p in pieces {
            starts.push(acc);
            acc += p.len().max(0.0);
        }
        let kappa_at = |s: f64| -> f64 {
            // Last piece whose start is ≤ s.
            let i = starts.partition_point(|&a| a <= s).saturating_sub(1);
            pieces.get(i).map_or(0.0, |p| p.curvature(s - starts[i]))
        };
        let mut pts = Vec::with_capacity(n + 1);
        let (mut x, mut y, mut th) = (0.0, 0.0, heading0);
        pts.push(PathPoint {
            x,
            y,
            theta: th,
            kappa: kappa_at(0.0),
            v: 0.0,
        });
        for i in 0..n {
            let s0 = i as f64 * DS_M;
            let km = kappa_at(s0 + 0.5 * DS_M);
            let thm = th + 0.5 * km * DS_M;
            // Chord of an arc of curvature km: exact on arcs and straights.
            let half = 0.5 * km * DS_M;
            let chord = if half.abs() > 1e-12 {
                DS_M * half.sin() / half
            } else {
                DS_M
            };
            x += chord * thm.cos();
            y += chord * thm.sin();
            th += km * DS_M;
            pts.push(PathPoint {
                x,
                y,
                theta: th,
                kappa: kappa_at((s0 + DS_M).min(total)),
                v: 0.0,
            });
        }
        let mut path = Path { pts };
        path.set_profile(limits);
        path
    }

    /// Fills the speed profile (see the module doc).
    fn set_profile(&mut self, l: &SpeedLimits) {
        let cruise = l.cruise_m_s.max(0.1);
        for p in &mut self.pts {
            let cap = if p.kappa.abs() > 1e-9 {
                (l.max_lat_acc_m_s2.max(0.1) / p.kappa.abs()).sqrt()
            } else {
                f64::INFINITY
            };
            p.v = cruise.min(cap);
        }
        // A curvature ahead must already be met: look ahead over the grid by
        // the braking pass; both ends at standstill.
        let n = self.pts.len();
        if let Some(last) = self.pts.last_mut() {
            last.v = 0.0;
        }
        let dec = 2.0 * l.decel_m_s2.max(0.1) * DS_M;
        for i in (0..n.saturating_sub(1)).rev() {
            let next = self.pts[i + 1].v;
            self.pts[i].v = self.pts[i].v.min((next * next + dec).sqrt());
        }
        self.pts[0].v = 0.0;
        let accel = 2.0 * l.accel_m_s2.max(0.1) * DS_M;
        for i in 1..n {
            let prev = self.pts[i - 1].v;
            self.pts[i].v = self.pts[i].v.min((prev * prev + accel).sqrt());
        }
    }

    /// Total length, m.
    pub fn length(&self) -> f64 {
        (self.pts.len().saturating_sub(1)) as f64 * DS_M
    }

    /// The grid point nearest to arc length `s` (clamped to the path).
    pub fn at(&self, s: f64) -> &PathPoint {
        let i = ((s / DS_M).round().max(0.0) as usize).min(self.pts.len() - 1);
        &self.pts[i]
    }

    /// Speed profile at `s` (linear between grid points), m/s.
    pub fn speed_at(&self, s: f64) -> f64 {
        let f = (s / DS_M).max(0.0);
        let i = (f.floor() as usize).min(self.pts.len() - 1);
        let j = (i + 1).min(self.pts.len() - 1);
        let w = (f - i as f64).clamp(0.0, 1.0);
        self.pts[i].v * (1.0 - w) + self.pts[j].v * w
    }

    /// Acceleration of the profile at `s`, d(v²/2)/ds, m/s².
    pub fn accel_at(&self, s: f64) -> f64 {
        let i = ((s / DS_M).floor().max(0.0) as usize).min(self.pts.len() - 1);
        let j = (i + 1).min(self.pts.len() - 1);
        if i == j {
            return 0.0;
        }
        let (a, b) = (self.pts[i].v, self.pts[j].v);
        (b * b - a * a) / (2.0 * DS_M)
    }

    /// Time to drive the profile, s (a lower bound on the driving time).
    pub fn profile_time(&self) -> f64 {
        self.pts
            .windows(2)
            .map(|w| DS_M / (0.5 * (w[0].v + w[1].v)).max(0.5))
            .sum()
    }

    /// Projects the point (x, y) on the path, searching grid points from
    /// `hint − 5` to `hint + 40`. Returns (index, arc length s m, cross-track
    /// error m (+ = point left of the path)).
    pub fn project(&self, x: f64, y: f64, hint: usize) -> (usize, f64, f64) {
        let lo = hint.saturating_sub(5);
        let hi = (hint + 40).min(self.pts.len() - 1);
        let mut best = (hint.min(self.pts.len() - 1), f64::INFINITY);
        for i in lo..=hi {
            let p = &self.pts[i];
            let d = (p.x - x).powi(2) + (p.y - y).powi(2);
            if d < best.1 {
                best = (i, d);
            }
        }
        let i = best.0;
        let p = &self.pts[i];
        let (s, c) = p.theta.sin_cos();
        let (dx, dy) = (x - p.x, y - p.y);
        let along = c * dx + s * dy;
        let cross = -s * dx + c * dy;
        let s_arc = (i as f64 * DS_M + along).clamp(0.0, self.length());
        (i, s_arc, cross)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: SpeedLimits = SpeedLimits {
        cruise_m_s: 10.0,
        max_lat_acc_m_s2: 3.5,
        accel_m_s2: 2.0,
        decel_m_s2: 3.0,
    };

    #[test]
    fn a_full_circle_closes_on_itself() {
        let r = 20.0;
        let p = Path::new(
            &[Piece::Clothoid {
                len_m: 2.0 * PI * r,
                k0: 1.0 / r,
                k1: 1.0 / r,
            }],
            0.3,
            &LIM,
        );
        let last = p.pts.last().unwrap();
        // Ends where it started (to the grid's rounding of the length, < DS_M).
        assert!(last.x.hypot(last.y) < DS_M, "{} {}", last.x, last.y);
        // Every point at distance r from the centre (−r sin ψ0, r cos ψ0).
        let (cx, cy) = (-r * 0.3f64.sin(), r * 0.3f64.cos());
        for q in &p.pts {
            assert!(((q.x - cx).hypot(q.y - cy) - r).abs() < 1e-6);
        }
    }

    #[test]
    fn a_turn_turns_by_its_angle() {
        let mut pieces = vec![Piece::straight(10.0)];
        pieces.extend(turn(PI, 12.0, 6.0));
        let p = Path::new(&pieces, 0.0, &LIM);
        assert!((p.pts.last().unwrap().theta - PI).abs() < 1e-3);
    }

    #[test]
    fn slalom_returns_to_the_entry_line_with_the_cone_offset() {
        let (d, a) = (24.0, 1.5);
        let p = Path::new(
            &[Piece::Slalom {
                spacing_m: d,
                offset_m: a,
                half_periods: 8,
            }],
            0.0,
            &LIM,
        );
        let last = p.pts.last().unwrap();
        assert!(last.y.abs() < 0.05 && last.theta.abs() < 1e-3, "{last:?}");
        // Widest point 2a (small-angle: y = a (1 − cos πs/D)), within 2 %.
        let ymax = p.pts.iter().map(|q| q.y).fold(f64::MIN, f64::max);
        assert!((ymax - 2.0 * a).abs() < 0.02 * 2.0 * a, "{ymax}");
    }

    #[test]
    fn profile_respects_its_limits() {
        let mut pieces = vec![Piece::straight(100.0)];
        pieces.extend(turn(PI, 12.0, 6.0));
        pieces.push(Piece::straight(100.0));
        let p = Path::new(&pieces, 0.0, &LIM);
        assert_eq!(p.pts[0].v, 0.0);
        assert_eq!(p.pts.last().unwrap().v, 0.0);
        for q in &p.pts {
            assert!(q.v <= 10.0 + 1e-12);
            assert!(q.v * q.v * q.kappa.abs() <= 3.5 + 1e-9);
        }
        for w in p.pts.windows(2) {
            let a = (w[1].v.powi(2) - w[0].v.powi(2)) / (2.0 * DS_M);
            assert!((-3.0 - 1e-9..=2.0 + 1e-9).contains(&a), "{a}");
        }
    }

    #[test]
    fn projection_gives_signed_cross_track_error() {
        let p = Path::new(&[Piece::straight(50.0)], 0.0, &LIM);
        let (_, s, e) = p.project(10.02, 0.7, 95);
        assert!((s - 10.02).abs() < 1e-9 && (e - 0.7).abs() < 1e-9);
        let (_, _, e) = p.project(10.0, -0.4, 95);
        assert!((e + 0.4).abs() < 1e-9);
    }
}
