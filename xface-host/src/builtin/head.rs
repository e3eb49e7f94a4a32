//! The built-in talking head: an adult head generated from a handful of profiles and features.
//!
//! The skin is a loft: horizontal slices (rows, top to bottom) of a superellipse-like outline
//! given by profiles of the head's width and front and back depth against height, sampled by
//! columns around the head (denser at the front). Features — brow ridge, eye sockets, nose with
//! wings and nostrils, cheekbones, lips, chin, ears — are smooth offsets along the outline's
//! normal. The eyes and the mouth are slits in the skin (the upper and lower lids and lips are
//! separate rows of vertices that meet at the corners), each edge rolled inward a little so the
//! lids and lips have thickness; the eyes are opened at rest, the lips closed. Inside: two
//! eyeballs (white, iris and pupil by vertex colour), upper and lower teeth, a tongue, and the
//! mouth's cavity so an open mouth is not a hole into the head. Units are millimetres, in the
//! MPEG-4 face frame: +x the face's left, +y up, +z toward the viewer.

use std::f32::consts::PI;

use xface_plugin_api::Vec3;

use super::parts::{BROWS, LIPS, PartsBuilder, SKIN, smoothstep};
use super::{BuiltinError, BuiltinMesh, HeadShape};

/// Columns around the head; the front midline is column `COLUMNS / 2`.
const COLUMNS: usize = 64;
/// Column density: 1 spreads columns evenly, less packs them at the front.
const FRONT_DENSITY: f32 = 0.5;

/// The eye line (where the eye slits are) and the mouth line.
const EYE_Y: f32 = 0.0;
const MOUTH_Y: f32 = -62.0;
/// Half the mouth's width, and the eye's inner and outer corners (face's left side).
const MOUTH_HALF_WIDTH: f32 = 25.0;
const EYE_INNER_X: f32 = 16.0;
const EYE_OUTER_X: f32 = 46.0;
/// How far the upper lid stands above the lower at the eye's middle (the iris diameter).
const EYE_OPENING: f32 = 11.0;
/// How far from the lid's middle (feature point 3.1) opening the eye lifts the skin: the
/// reach of the upper eyelid's zone in the config. At most the distance from 3.1 to the eye's
/// corners, which stay put.
pub(crate) const EYELID_REACH: f32 = 18.0;
/// The eyeballs: radius, and height of their centres.
const EYE_RADIUS: f32 = 12.5;
const EYE_CENTRE_Y: f32 = 4.5;

/// Feature point 7.1, the top of the spine: level with the ear canals, behind the face's
/// middle.
const HEAD_PIVOT: Vec3 = [0.0, -40.0, -20.0];

/// Rows: from each height to the next, in so many steps. Every height here is a row, the eye
/// and mouth lines included.
const ROW_SEGMENTS: [(f32, usize); 8] = [
    (123.0, 8),
    (62.0, 7),
    (26.0, 18),
    (-10.0, 12),
    (-50.0, 20),
    (-80.0, 16),
    (-130.0, 4),
    (-175.0, 0),
];

/// The head's outline against height: half width, front depth, back depth (from z = 0), and
/// the exponent of the front half's superellipse (above 2 a flatter face, below a pointier
/// chin). From anthropometric averages of adult heads.
const PROFILE: [(f32, [f32; 4]); 20] = [
    (125.0, [0.0, 0.0, 0.0, 2.0]),
    (118.0, [30.0, 33.0, 45.0, 2.0]),
    (105.0, [50.0, 56.0, 72.0, 2.1]),
    (85.0, [63.0, 74.0, 90.0, 2.3]),
    (60.0, [71.0, 86.0, 99.0, 2.5]),
    (35.0, [74.0, 91.0, 102.0, 2.6]),
    (15.0, [75.0, 90.0, 100.0, 2.7]),
    (0.0, [74.0, 88.0, 96.0, 2.7]),
    (-20.0, [72.0, 88.0, 88.0, 2.7]),
    (-40.0, [68.0, 89.0, 78.0, 2.6]),
    (-60.0, [63.0, 90.0, 66.0, 2.4]),
    (-78.0, [57.0, 88.0, 58.0, 2.1]),
    (-92.0, [52.0, 87.0, 54.0, 1.8]),
    (-104.0, [47.0, 85.0, 52.0, 1.6]),
    (-114.0, [44.0, 76.0, 52.0, 1.6]),
    (-121.0, [46.0, 62.0, 52.0, 1.8]),
    (-128.0, [49.0, 50.0, 52.0, 2.0]),
    (-140.0, [51.0, 46.0, 52.0, 2.0]),
    (-160.0, [52.0, 45.0, 51.0, 2.0]),
    (-175.0, [52.0, 45.0, 51.0, 2.0]),
];

/// Generates the head.
pub fn head(shape: &HeadShape) -> Result<BuiltinMesh, BuiltinError> {
    if !(0.8..=1.2).contains(&shape.width) {
        return Err(BuiltinError::Shape(format!(
            "width must be 0.8 to 1.2, found {}",
            shape.width
        )));
    }
    let mut builder = Builder::new(Sculpt::new(shape));
    builder.skin();
    builder.eyes();
    builder.mouth();
    Ok(builder.finish())
}

/// How far opening the eye lifts the skin vertex whose closed position is `closed`: the lift
/// `l` with `l = EYE_OPENING · (1 + cos(π·|closed + l·ŷ − middle| / EYELID_REACH))/2`, `middle`
/// the open lid's middle. `l − EYE_OPENING·(…)` increases strictly (the cosine term's slope is
/// below `π·EYE_OPENING / (2·EYELID_REACH)` < 1), so bisection finds the one root.
fn lid_lift(closed: Vec3, middle: Vec3) -> f32 {
    let weight = |lift: f32| {
        let d = [
            closed[0] - middle[0],
            closed[1] + lift - middle[1],
            closed[2] - middle[2],
        ];
        let distance = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if distance >= EYELID_REACH {
            0.0
        } else {
            0.5 * (1.0 + (PI * distance / EYELID_REACH).cos())
        }
    };
    let (mut low, mut high) = (0.0, EYE_OPENING);
    for _ in 0..40 {
        let lift = (low + high) / 2.0;
        if lift < EYE_OPENING * weight(lift) {
            low = lift;
        } else {
            high = lift;
        }
    }
    (low + high) / 2.0
}

/// A tiny deterministic PRNG (SplitMix64) for the seeded variations.
struct SplitMix(u64);

impl SplitMix {
    /// A number in `[-1, 1]`.
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
}

/// The shape: profiles and features, varied by the shape parameters.
struct Sculpt {
    width: f32,
    nose: f32,
    lips: f32,
    chin: f32,
    brow: f32,
}

fn bump(dx: f32, dy: f32, sx: f32, sy: f32) -> f32 {
    (-(dx / sx).powi(2) - (dy / sy).powi(2)).exp()
}

/// Monotone cubic interpolation (Fritsch–Carlson) of the profile column `k` at height `y`.
fn profile(y: f32, k: usize) -> f32 {
    let points: Vec<(f32, f32)> = PROFILE.iter().rev().map(|(py, v)| (*py, v[k])).collect();
    let n = points.len();
    if y <= points[0].0 {
        return points[0].1;
    }
    if y >= points[n - 1].0 {
        return points[n - 1].1;
    }
    let i = points.windows(2).position(|w| y <= w[1].0).unwrap_or(n - 2);
    let slope = |i: usize| (points[i + 1].1 - points[i].1) / (points[i + 1].0 - points[i].0);
    let tangent = |i: usize| -> f32 {
        if i == 0 || i == n - 1 {
            return slope(i.min(n - 2));
        }
        let (a, b) = (slope(i - 1), slope(i));
        if a * b <= 0.0 {
            0.0
        } else {
            2.0 / (1.0 / a + 1.0 / b)
        }
    };
    let (y0, y1) = (points[i].0, points[i + 1].0);
    let h = y1 - y0;
    let t = (y - y0) / h;
    let (h00, h10, h01, h11) = (
        2.0 * t.powi(3) - 3.0 * t * t + 1.0,
        t.powi(3) - 2.0 * t * t + t,
        -2.0 * t.powi(3) + 3.0 * t * t,
        t.powi(3) - t * t,
    );
    h00 * points[i].1 + h10 * h * tangent(i) + h01 * points[i + 1].1 + h11 * h * tangent(i + 1)
}

impl Sculpt {
    fn new(shape: &HeadShape) -> Sculpt {
        let mut random = SplitMix(shape.seed);
        let vary = |r: &mut SplitMix, amount: f32| {
            if shape.seed == 0 {
                1.0
            } else {
                1.0 + amount * r.next()
            }
        };
        Sculpt {
            width: shape.width,
            nose: vary(&mut random, 0.15),
            lips: vary(&mut random, 0.2),
            chin: vary(&mut random, 0.25),
            brow: vary(&mut random, 0.3),
        }
    }

    /// The outline point of row height `y` at angle `theta` (0 the front, +π/2 the face's
    /// left), and its outward horizontal normal.
    fn outline(&self, y: f32, theta: f32) -> (Vec3, Vec3) {
        let a = profile(y, 0) * self.width;
        let (depth, n) = if theta.cos() >= 0.0 {
            (profile(y, 1), profile(y, 3))
        } else {
            (profile(y, 2), 2.0)
        };
        let (s, c) = theta.sin_cos();
        let power = |v: f32| v.signum() * v.abs().powf(2.0 / n);
        let (x, z) = (a * power(s), depth * power(c));
        // Gradient of |x/a|^n + |z/b|^n.
        let gradient = |v: f32, r: f32| {
            if r > 0.0 {
                v.signum() * (v.abs() / r).powf(n - 1.0) / r
            } else {
                0.0
            }
        };
        let (gx, gz) = (gradient(x, a), gradient(z, depth));
        let length = (gx * gx + gz * gz).sqrt();
        let normal = if length > 0.0 {
            [gx / length, 0.0, gz / length]
        } else {
            [0.0, 1.0, 0.0]
        };
        ([x, y, z], normal)
    }

    /// How far the features lift the skin at a point of the outline, along its normal.
    fn relief(&self, p: Vec3) -> f32 {
        let [x, y, z] = p;
        let ax = x.abs();
        // The face's features fade out toward the sides.
        let front = smoothstep(0.0, 40.0, z);
        let brow =
            self.brow * 5.0 * (-((y - 21.0) / 6.0).powi(2)).exp() * smoothstep(62.0, 40.0, ax);
        let sockets = -8.0 * bump(ax - 31.0, y - 3.0, 17.0, 12.0);
        let cheekbones = 6.0 * bump(ax - 47.0, y + 16.0, 14.0, 12.0);
        let hollows = -3.0 * bump(ax - 40.0, y + 55.0, 12.0, 12.0)
            - 3.0 * bump(ax - 64.0, y - 28.0, 10.0, 18.0);
        front
            * (brow
                + sockets
                + cheekbones
                + hollows
                + self.nose(ax, y)
                + self.mouth(ax, y)
                + self.chin(ax, y))
    }

    fn nose(&self, ax: f32, y: f32) -> f32 {
        // The midline profile: nasion to tip along the bridge, then the columella under the tip.
        let height = if y > 8.0 {
            6.0 * smoothstep(20.0, 8.0, y)
        } else if y > -32.0 {
            6.0 + 24.0 * ((8.0 - y) / 40.0).powf(1.2)
        } else if y > -38.0 {
            30.0
        } else if y > -47.0 {
            30.0 - 25.0 * smoothstep(-38.0, -46.0, y)
        } else {
            5.0 * smoothstep(-53.0, -47.0, y)
        };
        let width = 6.5 + 6.0 * smoothstep(0.0, -35.0, y);
        let ridge = self.nose * height * (-(ax / width).powi(2)).exp();
        let tip = self.nose * 4.0 * bump(ax, y + 35.0, 8.0, 5.0);
        let wings = self.nose * 10.0 * bump(ax - 14.0, y + 40.0, 6.0, 5.5) + tip;
        let nostrils = -4.0 * bump(ax - 7.5, y + 45.0, 2.5, 2.0);
        let creases = -2.0 * bump(ax - 19.0, y + 40.0, 2.0, 6.0);
        ridge + wings + nostrils + creases
    }

    /// The lips: fuller in the middle and thinning to the corners, the upper one with a Cupid's
    /// bow.
    fn lips(&self, ax: f32, y: f32) -> f32 {
        let t = (ax / MOUTH_HALF_WIDTH).min(1.0);
        let taper = (1.0 - t * t).max(0.0).sqrt();
        let bow = 1.2 * (-((ax - 6.0) / 4.0).powi(2)).exp() - 0.8 * (-(ax / 2.5).powi(2)).exp();
        let upper_centre = -58.0 + bow;
        let upper = 2.6 * taper * (-((y - upper_centre) / (2.2 + 1.2 * taper)).powi(2)).exp();
        let lower = 3.6 * taper * (-((y + 66.5) / (2.0 + 2.5 * taper)).powi(2)).exp();
        self.lips * (upper + lower)
    }

    fn mouth(&self, ax: f32, y: f32) -> f32 {
        let (upper, lower) = (0.0, 0.0);
        let corners = -3.0 * bump(ax - MOUTH_HALF_WIDTH - 1.0, y - MOUTH_Y, 3.0, 3.0);
        let philtrum = -1.2 * bump(ax, y + 51.0, 2.5, 5.0);
        let fold = -3.0 * smoothstep(24.0, 14.0, ax) * (-((y + 80.0) / 4.0).powi(2)).exp();
        upper + lower + self.lips(ax, y) + corners + philtrum + fold
    }

    fn chin(&self, ax: f32, y: f32) -> f32 {
        self.chin * 7.0 * bump(ax, y + 100.0, 16.0, 9.0)
    }

    /// The skin colour at a point: lips and brows painted.
    fn colour(&self, p: Vec3) -> Vec3 {
        let [x, y, z] = p;
        let ax = x.abs();
        let front = smoothstep(20.0, 60.0, z);
        let lip = front
            * smoothstep(0.4, 1.4, self.lips(ax, y))
            * smoothstep(MOUTH_HALF_WIDTH + 1.0, MOUTH_HALF_WIDTH - 1.0, ax);
        let arch = 21.0 + 4.0 * (1.0 - ((ax - 32.0) / 20.0).powi(2)).max(0.0);
        let brow = front
            * smoothstep(10.0, 14.0, ax)
            * smoothstep(55.0, 50.0, ax)
            * smoothstep(3.0, 1.5, (y - arch).abs());
        let mix = |a: Vec3, b: Vec3, t: f32| [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t);
        mix(mix(SKIN, LIPS, lip), BROWS, brow)
    }
}

/// Heights of the rows, top to bottom.
fn row_heights() -> Vec<f32> {
    let mut rows = Vec::new();
    for pair in ROW_SEGMENTS.windows(2) {
        let ((from, steps), (to, _)) = (pair[0], pair[1]);
        rows.extend((0..steps).map(|k| from + (to - from) * k as f32 / steps as f32));
    }
    rows.push(ROW_SEGMENTS[ROW_SEGMENTS.len() - 1].0);
    rows
}

/// Angle of column `i`, 0 at the front (column `COLUMNS / 2`).
fn column_angle(i: usize) -> f32 {
    let s = 2.0 * i as f32 / COLUMNS as f32 - 1.0;
    PI * s * (FRONT_DENSITY + (1.0 - FRONT_DENSITY) * s * s)
}

struct Builder {
    sculpt: Sculpt,
    geometry: PartsBuilder,
    rows: Vec<f32>,
    /// Skin grid: `grid[row][column]` is a vertex.
    grid: Vec<Vec<u32>>,
    /// Lower copies of the slit vertices: (row, column) → vertex.
    lower_copies: Vec<((usize, usize), u32)>,
    /// The skin's slits: row and the columns of their two corners.
    slits: Vec<(usize, usize, usize)>,
    /// Eye centres.
    eye_centres: [Vec3; 2],
    /// How far opening the eyes lifted each skin vertex.
    lid_lifts: Vec<f32>,
    /// The rolled-in strips behind the upper lids' edges.
    upper_lid_strips: Vec<u32>,
}

impl Builder {
    fn new(sculpt: Sculpt) -> Builder {
        Builder {
            sculpt,
            geometry: PartsBuilder::default(),
            rows: row_heights(),
            grid: Vec::new(),
            lower_copies: Vec::new(),
            slits: Vec::new(),
            eye_centres: [[0.0; 3]; 2],
            lid_lifts: Vec::new(),
            upper_lid_strips: Vec::new(),
        }
    }

    fn row_of(&self, y: f32) -> usize {
        let mut best = 0;
        for (r, &ry) in self.rows.iter().enumerate() {
            if (ry - y).abs() < (self.rows[best] - y).abs() {
                best = r;
            }
        }
        best
    }

    /// The column of the front-left quarter nearest `x` on row `row` (its mirror is
    /// `COLUMNS - i`).
    fn column_at(&self, row: usize, x: f32) -> usize {
        (COLUMNS / 2..=3 * COLUMNS / 4)
            .min_by(|&a, &b| {
                let xa = self.geometry.positions[self.grid[row][a] as usize][0];
                let xb = self.geometry.positions[self.grid[row][b] as usize][0];
                (xa - x).abs().total_cmp(&(xb - x).abs())
            })
            .unwrap_or(COLUMNS / 2)
    }

    fn mirror(column: usize) -> usize {
        (COLUMNS - column) % COLUMNS
    }

    fn skin(&mut self) {
        self.geometry.begin("skin");
        let crown = self.geometry.vertex([0.0, 125.0, 0.0], SKIN);
        let rows = self.rows.clone();
        for &y in &rows {
            let mut ring = Vec::with_capacity(COLUMNS);
            for i in 0..COLUMNS {
                let (outline, normal) = self.sculpt.outline(y, column_angle(i));
                let lift = self.sculpt.relief(outline);
                let p = [0, 1, 2].map(|k| outline[k] + lift * normal[k]);
                ring.push(self.geometry.vertex(p, self.sculpt.colour(p)));
            }
            self.grid.push(ring);
        }
        let bottom_y = rows[rows.len() - 1];
        let neck = self.geometry.vertex(
            [
                0.0,
                bottom_y,
                (profile(bottom_y, 1) - profile(bottom_y, 2)) / 2.0,
            ],
            SKIN,
        );

        let eye_row = self.row_of(EYE_Y);
        let mouth_row = self.row_of(MOUTH_Y);
        let (eye_in, eye_out) = (
            self.column_at(eye_row, EYE_INNER_X),
            self.column_at(eye_row, EYE_OUTER_X),
        );
        let mouth_corner = self.column_at(mouth_row, MOUTH_HALF_WIDTH);
        self.slits = vec![
            (mouth_row, Self::mirror(mouth_corner), mouth_corner),
            (eye_row, eye_in, eye_out),
            (eye_row, Self::mirror(eye_out), Self::mirror(eye_in)),
        ];
        let eye_middle = (eye_in + eye_out) / 2;
        self.open_eyes(eye_row, [eye_middle, Self::mirror(eye_middle)]);
        self.split_slits();
        self.skin_triangles(crown, neck);
        self.roll_slit_edges();
        let ears = [self.ear(1.0), self.ear(-1.0)];
        self.place_skin_points(eye_row, mouth_row, mouth_corner, eye_in, eye_out);
        self.place_ear_points(ears);
    }

    /// Opens the eyes: lifts the upper lids (the slit row and the rows above each eye) by
    /// `EYE_OPENING · (1 + cos(π·d/EYELID_REACH))/2`, `d` the distance of the lifted vertex from
    /// the lifted lid middle (feature point 3.1). That is exactly what a raised-cosine closing
    /// of the lid by `EYE_OPENING` about 3.1 with a zone reaching `EYELID_REACH` undoes, so
    /// FAPs 19 and 20 at one IRISD close the lids along their whole length.
    fn open_eyes(&mut self, eye_row: usize, middles: [usize; 2]) {
        self.lid_lifts = vec![0.0; self.geometry.positions.len()];
        for column in middles {
            let closed_middle = self.geometry.positions[self.grid[eye_row][column] as usize];
            let middle = [
                closed_middle[0],
                closed_middle[1] + EYE_OPENING,
                closed_middle[2],
            ];
            for row in 0..=eye_row {
                for i in 0..COLUMNS {
                    let v = self.grid[row][i] as usize;
                    let closed = self.geometry.positions[v];
                    let lift = lid_lift(closed, middle);
                    self.geometry.positions[v][1] += lift;
                    self.lid_lifts[v] += lift;
                }
            }
        }
    }

    /// Gives every slit's interior vertices a lower copy, for the rows below to use: the
    /// originals stay the upper edge. The eye's lower copies are at the slit's rest height.
    fn split_slits(&mut self) {
        for (row, from, to) in self.slits.clone() {
            for i in from + 1..to {
                let original = self.grid[row][i] as usize;
                let mut p = self.geometry.positions[original];
                p[1] -= self.lid_lifts[original];
                let colour = self.geometry.colours[original];
                let copy = self.geometry.vertex(p, colour);
                self.lower_copies.push(((row, i), copy));
            }
        }
    }

    fn lower(&self, row: usize, column: usize) -> u32 {
        self.lower_copies
            .iter()
            .find(|(key, _)| *key == (row, column))
            .map_or(self.grid[row][column], |(_, v)| *v)
    }

    fn skin_triangles(&mut self, crown: u32, neck: u32) {
        let mut triangles = Vec::new();
        let last = self.grid.len() - 1;
        for i in 0..COLUMNS {
            let j = (i + 1) % COLUMNS;
            triangles.push([crown, self.grid[0][i], self.grid[0][j]]);
            triangles.push([neck, self.grid[last][j], self.grid[last][i]]);
        }
        for row in 0..last {
            for i in 0..COLUMNS {
                let j = (i + 1) % COLUMNS;
                // The row below a slit hangs from the slit's lower copies.
                let (a, b) = (self.lower(row, i), self.lower(row, j));
                let (c, d) = (self.grid[row + 1][i], self.grid[row + 1][j]);
                // Split each quad along the diagonal that mirrors across the midline.
                if i >= COLUMNS / 2 {
                    triangles.push([a, c, d]);
                    triangles.push([a, d, b]);
                } else {
                    triangles.push([a, c, b]);
                    triangles.push([b, c, d]);
                }
            }
        }
        self.geometry.parts[0].2 = triangles;
    }

    /// Rolls each slit edge inward by a few rows, so lids and lips have thickness and no gap
    /// shows between them and what lies behind.
    fn roll_slit_edges(&mut self) {
        let mouth_row = self.row_of(MOUTH_Y);
        for (row, from, to) in self.slits.clone() {
            let is_mouth = row == mouth_row;
            for upper in [true, false] {
                let edge: Vec<u32> = (from..=to)
                    .map(|i| {
                        if upper {
                            self.grid[row][i]
                        } else {
                            self.lower(row, i)
                        }
                    })
                    .collect();
                let mut previous = edge.clone();
                for step in 1..=3 {
                    let s = step as f32;
                    let next: Vec<u32> = edge
                        .iter()
                        .map(|&v| {
                            let p = self.geometry.positions[v as usize];
                            let inward = if is_mouth {
                                [0.0, if upper { 0.9 } else { -0.9 } * s, -3.0 * s]
                            } else {
                                let centre = self.eye_centre_for(p[0]);
                                let towards = [0, 1, 2].map(|k| centre[k] - p[k]);
                                let length = (towards.iter().map(|t| t * t).sum::<f32>())
                                    .sqrt()
                                    .max(1e-6);
                                towards.map(|t| t / length * 1.5 * s)
                            };
                            let colour = if is_mouth { LIPS } else { SKIN };
                            self.geometry
                                .vertex([0, 1, 2].map(|k| p[k] + inward[k]), colour)
                        })
                        .collect();
                    if upper && !is_mouth {
                        self.upper_lid_strips.extend(&next);
                    }
                    for k in 0..edge.len() - 1 {
                        let (a, b, c, d) = (previous[k], previous[k + 1], next[k], next[k + 1]);
                        // Faces toward the opening: the upper edge's strip faces down, the
                        // lower's up.
                        if upper {
                            self.geometry.parts[0].2.push([a, d, b]);
                            self.geometry.parts[0].2.push([a, c, d]);
                        } else {
                            self.geometry.parts[0].2.push([a, b, d]);
                            self.geometry.parts[0].2.push([a, d, c]);
                        }
                    }
                    previous = next;
                }
            }
        }
    }

    /// Where an eyeball sits: behind the middle of its opening, its front 1.5 mm behind the lids'
    /// rest surface, so a closed lid covers it.
    fn eye_centre_for(&self, x: f32) -> Vec3 {
        let middle = (EYE_INNER_X + EYE_OUTER_X) / 2.0;
        let side = if x >= 0.0 { 0 } else { 1 };
        if self.eye_centres[side] != [0.0; 3] {
            return self.eye_centres[side];
        }
        let x = middle * if side == 0 { 1.0 } else { -1.0 };
        let lid = self.surface_z(x, EYE_Y);
        let front = (EYE_RADIUS * EYE_RADIUS - (EYE_CENTRE_Y - EYE_Y).powi(2)).sqrt();
        [x, EYE_CENTRE_Y, lid - front - 1.5]
    }

    /// The skin's depth at a point of the face (from the sculpt, before any slit is opened).
    fn surface_z(&self, x: f32, y: f32) -> f32 {
        let mut theta = 0.0f32;
        // Find the column angle whose outline reaches `x` (bisection on the front half).
        let (mut low, mut high) = (-PI / 2.0, PI / 2.0);
        for _ in 0..40 {
            theta = (low + high) / 2.0;
            let (p, n) = self.sculpt.outline(y, theta);
            let lift = self.sculpt.relief(p);
            if p[0] + lift * n[0] < x {
                low = theta;
            } else {
                high = theta;
            }
        }
        let (p, n) = self.sculpt.outline(y, theta);
        p[2] + self.sculpt.relief(p) * n[2]
    }

    /// The skin's feature points, by construction: on the slits, on the midline column, and at
    /// the rows and columns of the features.
    fn place_skin_points(
        &mut self,
        eye_row: usize,
        mouth_row: usize,
        mouth_corner: usize,
        eye_in: usize,
        eye_out: usize,
    ) {
        let mid = COLUMNS / 2;
        let at = |b: &Builder, y: f32, x: f32| -> (usize, usize) {
            let row = b.row_of(y);
            (row, b.column_at(row, x))
        };
        let pair =
            |b: &mut Builder, left: &str, right: &str, row: usize, column: usize, lower: bool| {
                let pick = |b: &Builder, c: usize| {
                    if lower {
                        b.lower(row, c)
                    } else {
                        b.grid[row][c]
                    }
                };
                let (l, r) = (pick(b, column), pick(b, Self::mirror(column)));
                b.geometry.place(left, "skin", l);
                b.geometry.place(right, "skin", r);
            };
        let single = |b: &mut Builder, point: &str, row: usize, lower: bool| {
            let v = if lower {
                b.lower(row, mid)
            } else {
                b.grid[row][mid]
            };
            b.geometry.place(point, "skin", v);
        };
        // Mouth: the slit's middle and corners, halfway along it, and the outer contours.
        single(self, "2.2", mouth_row, false);
        single(self, "2.3", mouth_row, true);
        pair(self, "2.4", "2.5", mouth_row, mouth_corner, false);
        let half_way = (mid + mouth_corner) / 2;
        pair(self, "2.6", "2.7", mouth_row, half_way, false);
        pair(self, "2.8", "2.9", mouth_row, half_way, true);
        let (upper_row, lower_row) = (self.row_of(-54.0), self.row_of(-71.0));
        single(self, "8.1", upper_row, false);
        single(self, "8.2", lower_row, false);
        pair(self, "8.3", "8.4", mouth_row, mouth_corner + 1, false);
        let (r, c) = at(self, -55.5, MOUTH_HALF_WIDTH / 2.0);
        pair(self, "8.5", "8.6", r, c, false);
        let (r, c) = at(self, -69.5, MOUTH_HALF_WIDTH / 2.0);
        pair(self, "8.7", "8.8", r, c, false);
        // 8.9 is the right high point of Cupid's bow, 8.10 the left.
        let (r, c) = at(self, -54.5, 6.0);
        pair(self, "8.10", "8.9", r, c, false);
        // Chin and jaw.
        single(self, "2.1", self.row_of(-117.0), false);
        single(self, "2.10", self.row_of(-100.0), false);
        let (r, c) = at(self, -108.0, 18.0);
        pair(self, "2.11", "2.12", r, c, false);
        let jaw_row = self.row_of(-92.0);
        let jaw = (COLUMNS / 2..COLUMNS).max_by(|&a, &b| {
            let (pa, pb) = (
                self.geometry.positions[self.grid[jaw_row][a] as usize],
                self.geometry.positions[self.grid[jaw_row][b] as usize],
            );
            (pa[0] - 0.2 * pa[2]).total_cmp(&(pb[0] - 0.2 * pb[2]))
        });
        pair(self, "2.13", "2.14", jaw_row, jaw.unwrap_or(mid), false);
        // Eyes: the slit's middle (upper and lower lid), its corners, and the lids' outer skin.
        let eye_middle = (eye_in + eye_out) / 2;
        pair(self, "3.1", "3.2", eye_row, eye_middle, false);
        pair(self, "3.3", "3.4", eye_row, eye_middle, true);
        // 3.7 is the left corner of the left eye (outer), 3.11 its right corner (inner); the
        // right eye's left corner 3.8 is its inner one.
        pair(self, "3.7", "3.12", eye_row, eye_out, false);
        pair(self, "3.11", "3.8", eye_row, eye_in, false);
        pair(self, "3.13", "3.14", eye_row - 3, eye_middle, false);
        pair(self, "3.9", "3.10", eye_row + 2, eye_middle, false);
        // Eyebrows: inner end, top, outer end (4.1 is the left brow's right, inner, corner).
        let (r, c) = at(self, 22.0, 14.0);
        pair(self, "4.1", "4.2", r, c, false);
        let (r, c) = at(self, 25.0, 32.0);
        pair(self, "4.3", "4.4", r, c, false);
        let (r, c) = at(self, 20.0, 50.0);
        pair(self, "4.5", "4.6", r, c, false);
        // Cheeks.
        let (r, c) = at(self, -45.0, 40.0);
        pair(self, "5.1", "5.2", r, c, false);
        let (r, c) = at(self, -18.0, 47.0);
        pair(self, "5.3", "5.4", r, c, false);
        // Nose: wings, tip, under the tip, the bone.
        let (r, c) = at(self, -40.0, 17.0);
        pair(self, "9.1", "9.2", r, c, false);
        single(self, "9.3", self.row_of(-35.0), false);
        let (r, c) = at(self, -45.0, 8.0);
        pair(self, "9.5", "9.4", r, c, false);
        let (r, c) = at(self, -4.0, 6.0);
        pair(self, "9.7", "9.6", r, c, false);
        single(self, "9.12", self.row_of(-16.0), false);
        let (r, c) = at(self, -16.0, 9.0);
        pair(self, "9.13", "9.14", r, c, false);
        single(self, "9.15", self.row_of(-47.0), false);
        // Hairline and skull.
        single(self, "11.1", self.row_of(80.0), false);
        let (r, c) = at(self, 74.0, 40.0);
        pair(self, "11.3", "11.2", r, c, false);
        self.geometry.place("11.4", "skin", 0);
        let back = self.grid[self.row_of(40.0)][0];
        self.geometry.place("11.6", "skin", back);
    }

    /// An ear: a flattened ellipsoid (a closed component of the skin) standing out of the side
    /// of the head, tilted back, its outer face hollowed into a concha. Returns its vertices.
    fn ear(&mut self, side: f32) -> std::ops::Range<u32> {
        let (y, z) = (-8.0, -6.0);
        let (outline, _) = self.sculpt.outline(y, side * PI / 2.0);
        let centre = [outline[0] + side * 7.0, y, z];
        let (tilt_sin, tilt_cos) = 0.35f32.sin_cos();
        let first = self.geometry.positions.len() as u32;
        self.geometry.sphere("skin", 12, 20, &move |d: Vec3| {
            // d.z is outward, d.y up, d.x backward in the ear's own frame.
            let outward = 6.0 * d[2]
                - 3.5 * (d[2] > 0.3) as u8 as f32 * bump(d[0] + 0.1, d[1] + 0.15, 0.35, 0.4);
            let (up, back) = (31.0 * d[1], 15.0 * d[0] + 4.0 * d[1].max(0.0));
            // Tilted so the back rim stands further out than the front.
            let out = outward * tilt_cos + back * tilt_sin;
            let back = back * tilt_cos - outward * tilt_sin;
            (
                [centre[0] + side * out, centre[1] + up, centre[2] - back],
                SKIN,
            )
        });
        first..self.geometry.positions.len() as u32
    }

    fn place_ear_points(&mut self, ears: [std::ops::Range<u32>; 2]) {
        let ear: Vec<(u32, Vec3)> = ears[0]
            .clone()
            .map(|v| (v, self.geometry.positions[v as usize]))
            .collect();
        let right_ear = ears[1].clone();
        let pick = |score: &dyn Fn(Vec3) -> f32| -> u32 {
            ear.iter()
                .max_by(|a, b| score(a.1).total_cmp(&score(b.1)))
                .map_or(0, |e| e.0)
        };
        // Where the ear meets the head: its front, innermost vertices, high and low.
        let attached = |p: Vec3| p[2] - 2.0 * p[0];
        let top_front = pick(&|p| if p[1] > 5.0 { attached(p) } else { f32::MIN });
        let lobe_front = pick(&|p| if p[1] < -25.0 { attached(p) } else { f32::MIN });
        let back = pick(&|p| -p[2]);
        let lobe = pick(&|p| -p[1]);
        let top = pick(&|p| p[1]);
        for (left, right, v) in [
            ("10.1", "10.2", top_front),
            ("10.3", "10.4", back),
            ("10.5", "10.6", lobe_front),
            ("10.7", "10.8", lobe),
            ("10.9", "10.10", top),
        ] {
            let p = self.geometry.positions[v as usize];
            let mirrored = self.nearest(right_ear.clone(), [-p[0], p[1], p[2]]);
            self.geometry.place(left, "skin", v);
            self.geometry.place(right, "skin", mirrored);
        }
    }

    fn nearest(&self, among: std::ops::Range<u32>, target: Vec3) -> u32 {
        among
            .min_by(|&a, &b| {
                let d = |v: u32| {
                    let p = self.geometry.positions[v as usize];
                    (0..3).map(|k| (p[k] - target[k]).powi(2)).sum::<f32>()
                };
                d(a).total_cmp(&d(b))
            })
            .unwrap_or(0)
    }

    fn eyes(&mut self) {
        self.eye_centres = [self.eye_centre_for(1.0), self.eye_centre_for(-1.0)];
        for (side, name, pupil) in [(0, "left_eye", "3.5"), (1, "right_eye", "3.6")] {
            self.geometry
                .eyeball(name, pupil, self.eye_centres[side], EYE_RADIUS);
        }
    }

    /// Teeth, tongue and the mouth's cavity, behind the lips.
    fn mouth(&mut self) {
        let lips = self.surface_z(0.0, MOUTH_Y);
        for (name, top, bottom, radius, front, gum, edge) in [
            (
                "upper_teeth",
                -53.0,
                MOUTH_Y - 0.5,
                24.0,
                lips - 10.0,
                "9.8",
                "9.9",
            ),
            (
                "lower_teeth",
                MOUTH_Y + 1.0,
                -71.0,
                22.5,
                lips - 11.5,
                "9.10",
                "9.11",
            ),
        ] {
            self.geometry.begin(name);
            let centre = [0.0, 0.0, front - radius];
            let (gum_vertex, edge_vertex) =
                self.geometry.arch(name, centre, radius, [top, bottom], 6.0);
            let (gum_vertex, edge_vertex) = if name == "upper_teeth" {
                (gum_vertex, edge_vertex)
            } else {
                (edge_vertex, gum_vertex)
            };
            self.geometry.place(gum, name, gum_vertex);
            self.geometry.place(edge, name, edge_vertex);
            if name == "lower_teeth" {
                // The jaw's feature point on the teeth, as Xface places it.
                self.geometry.place("2.1", name, gum_vertex);
            }
        }
        // The tongue rests on the lower jaw: its underside carries the jaw's point too.
        self.geometry
            .tongue([0.0, -68.0, lips - 32.0], [15.0, 5.0, 14.0]);

        self.geometry.cavity(
            [0.0, MOUTH_Y - 1.0, lips - 30.0],
            [28.0, 16.0, 27.0],
            lips - 6.0,
        );
    }

    fn finish(self) -> BuiltinMesh {
        let mouth_row = self.row_of(MOUTH_Y);
        let pairs = |mouth: bool| {
            self.lower_copies
                .iter()
                .filter(|((row, _), _)| (*row == mouth_row) == mouth)
                .map(|&((row, column), lower)| (self.grid[row][column], lower))
                .collect()
        };
        let (lid_pairs, lip_pairs) = (pairs(false), pairs(true));
        let upper_lids = [1.0f32, -1.0].map(|side| {
            let lifted =
                (0..self.lid_lifts.len() as u32).filter(|&v| self.lid_lifts[v as usize] > 1e-4);
            let mut lid: Vec<u32> = lifted
                .chain(self.upper_lid_strips.iter().copied())
                .filter(|&v| self.geometry.positions[v as usize][0] * side > 0.0)
                .collect();
            lid.sort_unstable();
            lid
        });
        let (mesh, feature_points) = self.geometry.finish();
        BuiltinMesh {
            mesh,
            lid_pairs,
            lip_pairs,
            upper_lids,
            feature_points,
            eye_centres: self.eye_centres,
            head_pivot: HEAD_PIVOT,
        }
    }
}
