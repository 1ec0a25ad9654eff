//! Where the rig runs out: the parts of the object that no candidate light lets the cameras
//! measure (≥ 1 T_diff and ≥ 2 T_spec observations), grouped by the way they face, each with a
//! station — a camera with the paper's rig of lights around it — that would measure them, and how
//! many of the part's texels that station's rig would make measurable (counted on the CPU BVH,
//! the same visibility and classification as the plan's own).

use super::{NEED_DIFFUSE, NEED_SPECULAR};
use crate::capture::Camera;
use crate::gpu::trace_rays::offset_ray;
use crate::inverse::observe::{classify, Class, ClassifyOptions, Geometry, MIN_COS};
use crate::scene::camera::Frame;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;

/// Directions the unmeasurable texels are grouped by: the 26 of a cube's faces, edges and
/// corners, each named by its signed axes ("+x", "+x−z", …).
fn directions() -> Vec<(String, Vec3)> {
    let mut out = Vec::new();
    for x in -1i32..=1 {
        for y in -1i32..=1 {
            for z in -1i32..=1 {
                if (x, y, z) == (0, 0, 0) {
                    continue;
                }
                let name: String = [(x, 'x'), (y, 'y'), (z, 'z')]
                    .iter()
                    .filter(|(c, _)| *c != 0)
                    .map(|(c, a)| format!("{}{a}", if *c > 0 { '+' } else { '−' }))
                    .collect();
                out.push((name, Vec3::new(x as f32, y as f32, z as f32).normalize()));
            }
        }
    }
    out
}

/// A station that would measure a region: its camera and what its rig would add.
#[derive(Clone, Debug, Serialize)]
pub struct Station {
    /// Camera position.
    pub position: [f32; 3],
    /// The point it looks at (the region's centre).
    pub look_at: [f32; 3],
    /// Vertical field of view that holds the region (degrees).
    pub fov_y_deg: f32,
    /// The region's texels this station and its rig (60 lights on a 10 × 6 grid at 5 cm around
    /// the camera) would make measurable, with the capture's candidates (counted on at most
    /// [`SAMPLE`] of them, scaled to the region).
    pub measurable: usize,
}

/// Texels that every candidate light leaves unmeasurable, facing one way.
#[derive(Clone, Debug, Serialize)]
pub struct Region {
    /// The direction they face: the nearest of the 26 of a cube's faces, edges and corners,
    /// named by its signed axes ("+x", "+x−z", …).
    pub facing: String,
    /// Texels in the region.
    pub texels: usize,
    /// Of them, seen by no camera.
    pub unseen: usize,
    /// Of them, without a diffuse-only observation.
    pub no_diffuse: usize,
    /// Of them, with fewer than two specular observations (highlights).
    pub no_highlight: usize,
    /// Share of the covered texels (%).
    pub share: f64,
    /// Centre of the region's texels.
    pub centre: [f32; 3],
    /// Their mean normal.
    pub normal: [f32; 3],
    /// A station that would measure it.
    pub station: Station,
}

impl Region {
    /// One line for the terminal.
    pub fn describe(&self) -> String {
        // The capture's world frame is in metres (capture-format.md).
        let v = |a: [f32; 3]| format!("({:.3}, {:.3}, {:.3}) m", a[0], a[1], a[2]);
        let mut missing = Vec::new();
        if self.unseen > 0 {
            missing.push(format!("{} seen by no camera", self.unseen));
        }
        missing.push(format!("{} without a diffuse-only view", self.no_diffuse));
        missing.push(format!("{} without two highlights", self.no_highlight));
        let fix = if self.station.measurable == 0 {
            "no station along their normal or 40° off it, at the cameras' distance, would measure any: they face another part of the object".to_string()
        } else {
            format!(
                "a station at {} looking there (fov {:.0}°) would make about {} of them measurable",
                v(self.station.position),
                self.station.fov_y_deg,
                self.station.measurable
            )
        };
        format!(
            "{} texels ({:.1}%) facing {} around {} ({}): {fix}",
            self.texels,
            self.share,
            self.facing,
            v(self.centre),
            missing.join(", ")
        )
    }
}

/// Regions smaller than this share of the covered texels, or than [`MIN_TEXELS`], are not reported.
const MIN_SHARE: f64 = 0.01;
/// See [`MIN_SHARE`].
const MIN_TEXELS: usize = 16;
/// Most regions reported (largest first).
const MAX_REGIONS: usize = 6;
/// Most texels of a region a proposed station is tried on.
pub const SAMPLE: usize = 2000;
/// Tilt of the oblique stations tried off a region's normal (radians): a view that far off the
/// normal gives diffuse-only observations under the rig, one along it gives highlights.
const TILT: f32 = 0.7;

/// Groups the texels that `all` (per texel: T_diff, T_spec counts with every candidate light)
/// leaves unmeasurable, and proposes a station for each group.
pub fn unmeasurable(
    scene: &Scene,
    geo: &Geometry,
    all: &[(u32, u32)],
    alpha: f32,
    opts: &ClassifyOptions,
) -> Vec<Region> {
    let covered = scene.atlas.covered();
    let dirs = directions();
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); dirs.len()];
    for (t, texel) in scene.atlas.texels.iter().enumerate() {
        let Some(texel) = texel else { continue };
        if all[t].0 >= NEED_DIFFUSE && all[t].1 >= NEED_SPECULAR {
            continue;
        }
        let best = (0..dirs.len()).max_by(|&a, &b| {
            texel.normal.dot(dirs[a].1).total_cmp(&texel.normal.dot(dirs[b].1)).then(b.cmp(&a))
        });
        groups[best.expect("directions")].push(t);
    }
    // The stations stand as far from the object as the capture's cameras do (their median).
    let mut dists: Vec<f32> = geo.cameras.iter().map(|c| (c.frame.origin - scene.center).length()).collect();
    dists.sort_by(f32::total_cmp);
    let distance = dists.get(dists.len() / 2).copied().unwrap_or(4.0 * scene.radius).max(2.0 * scene.radius);
    let min = (MIN_SHARE * covered as f64).max(MIN_TEXELS as f64);
    let mut regions: Vec<Region> = groups
        .iter()
        .zip(&dirs)
        .filter(|(g, _)| g.len() as f64 >= min)
        .map(|(g, (label, _))| region((scene, geo), all, (g, label), covered, distance, (alpha, opts)))
        .collect();
    regions.sort_by_key(|r| std::cmp::Reverse(r.texels));
    regions.truncate(MAX_REGIONS);
    regions
}

/// The region of `texels` (facing `label`), out of `covered` texels, with the station at
/// `distance` that would measure it, classified under `alpha` by `opts`.
fn region(
    (scene, geo): (&Scene, &Geometry),
    all: &[(u32, u32)],
    (texels, label): (&[usize], &str),
    covered: usize,
    distance: f32,
    (alpha, opts): (f32, &ClassifyOptions),
) -> Region {
    let at = |t: usize| scene.atlas.texels[t].expect("covered texel");
    let n = texels.len() as f32;
    let centre = texels.iter().map(|&t| at(t).pos).sum::<Vec3>() / n;
    let normal = texels.iter().map(|&t| at(t).normal).sum::<Vec3>().normalize_or_zero();
    let step = texels.len().div_ceil(SAMPLE).max(1);
    let sample: Vec<usize> = texels.iter().copied().step_by(step).collect();
    // Along the normal (highlights), and tilted four ways off it (diffuse-only views): the one
    // that makes the most of the region measurable.
    let (t1, t2) = normal.any_orthonormal_pair();
    let views = [
        normal,
        normal + t1 * TILT.tan(),
        normal - t1 * TILT.tan(),
        normal + t2 * TILT.tan(),
        normal - t2 * TILT.tan(),
    ];
    // (Reversed, so that a tie goes to the first view: `max_by_key` keeps the last maximum.)
    let (camera, fov_y_deg, gain) = views
        .iter()
        .rev()
        .map(|v| {
            let position = centre + v.normalize() * distance;
            // The smallest field of view that holds every texel of the region, with a margin.
            let axis = (centre - position).normalize();
            let half = texels
                .iter()
                .map(|&t| axis.dot((at(t).pos - position).normalize()).clamp(-1.0, 1.0).acos())
                .fold(0.0f32, f32::max);
            let fov = (2.0 * half.to_degrees() * 1.1).clamp(5.0, 120.0);
            let up = if axis.cross(Vec3::Y).length() > 0.1 { Vec3::Y } else { Vec3::Z };
            let camera = Camera::look_at(position, centre, up, fov, 256, 256);
            let gain = station_gain(scene, all, &sample, &camera, alpha, opts);
            (camera, fov, gain)
        })
        .max_by_key(|c| c.2)
        .expect("views");
    let measurable = gain * texels.len() / sample.len().max(1);
    let position: Vec3 = camera.origin.map(Vec3::from).unwrap_or(centre);
    let unseen = texels.iter().filter(|&&t| !geo.cameras.iter().any(|c| c.visible[t])).count();
    let no_diffuse = texels.iter().filter(|&&t| all[t].0 < NEED_DIFFUSE).count();
    let no_highlight = texels.iter().filter(|&&t| all[t].1 < NEED_SPECULAR).count();
    Region {
        facing: label.to_string(),
        texels: texels.len(),
        unseen,
        no_diffuse,
        no_highlight,
        share: 100.0 * texels.len() as f64 / covered.max(1) as f64,
        centre: centre.into(),
        normal: normal.into(),
        station: Station { position: position.into(), look_at: centre.into(), fov_y_deg, measurable },
    }
}

/// Texels of `texels` that reach ≥ 1 T_diff and ≥ 2 T_spec once `camera` and its rig are added
/// to what the candidates give (`all`).
fn station_gain(
    scene: &Scene,
    all: &[(u32, u32)],
    texels: &[usize],
    camera: &Camera,
    alpha: f32,
    opts: &ClassifyOptions,
) -> usize {
    let frame = Frame::new(camera);
    let lights: Vec<Vec3> =
        crate::truth::synth::rig(camera, 1.0).iter().filter_map(|l| l.position.map(Vec3::from)).collect();
    let off = scene.visibility_offset();
    // Facing `target` at a usable angle and nothing between: the plan's own test (observe.rs).
    let clear = |p: Vec3, n: Vec3, target: Vec3| {
        if n.dot((target - p).normalize_or_zero()) < MIN_COS {
            return false;
        }
        let ray = offset_ray(p, n, target, off);
        !scene.bvh.trace_any(ray.origin.into(), ray.dir.into(), ray.tmax)
    };
    texels
        .par_iter()
        .filter(|&&t| {
            let texel = scene.atlas.texels[t].expect("covered texel");
            if !frame.in_frame(texel.pos) || !clear(texel.pos, texel.normal, frame.origin) {
                return false;
            }
            let wo = (frame.origin - texel.pos).normalize();
            let (mut d, mut s) = all[t];
            for &l in &lights {
                if !clear(texel.pos, texel.normal, l) {
                    continue;
                }
                match classify(texel.normal, (l - texel.pos).normalize(), wo, alpha, opts) {
                    Class::Diffuse => d += 1,
                    Class::Specular => s += 1,
                    Class::None => {}
                }
            }
            d >= NEED_DIFFUSE && s >= NEED_SPECULAR
        })
        .count()
}
