//! `gpu-reflect export --mitsuba DIR`: the capture and an estimate as a Mitsuba 3 scene. DIR gets
//! `scene.xml` (the mesh, the maps as bitmaps, every camera as a `perspective` sensor with its
//! intrinsics, one include per light as a `point` or `directional` emitter), the maps, the mesh,
//! `shots.json`, and the Ward BSDF of `docs/capture-format.md` as a Python plugin (`ward.py`)
//! that `render.py`, the loader, registers before it loads the scene.

use crate::capture::{Capture, Emitter};
use crate::error::{Error, Result};
use crate::report::html::escape;
use crate::scene::camera::Frame;
use crate::util::fsutil::write_atomic;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// The Ward BSDF plugin (Mitsuba 3, Python).
pub const WARD_PY: &str = include_str!("../../assets/mitsuba/ward.py");
/// The loader: registers the plugin, loads `scene.xml` for a shot's light, renders its sensor.
pub const RENDER_PY: &str = include_str!("../../assets/mitsuba/render.py");

/// One shot of the exported scene: which sensor and which light include render it.
#[derive(Clone, Debug, Serialize)]
pub struct MitsubaShot {
    /// The capture's camera name (the sensor's id).
    pub camera: String,
    /// The light's index (`lights/light<K>.xml`).
    pub light: usize,
    /// The capture's image of this shot, relative to the capture.
    pub image: String,
}

/// What the export wrote.
#[derive(Clone, Debug, Serialize)]
pub struct MitsubaReport {
    /// Sensors (one per camera).
    pub sensors: usize,
    /// Light includes.
    pub lights: usize,
    /// Shots listed in `shots.json`.
    pub shots: usize,
}

/// A 4×4 row-major matrix as Mitsuba's `matrix value` string.
fn matrix(m: [[f32; 4]; 4]) -> String {
    m.iter().flatten().map(|v| format!("{v}")).collect::<Vec<_>>().join(" ")
}

fn triple(v: glam::Vec3) -> String {
    format!("{}, {}, {}", v.x, v.y, v.z)
}

/// A camera as a Mitsuba `perspective` sensor. Mitsuba's camera looks along local +z with +x to
/// the left and +y up, so the columns of `to_world` are −right, −down, forward and the centre.
/// The principal point is an offset in units of the film size, in the sense of Mitsuba's sample
/// space (x right, y down): (W/2 − cx)/W and (H/2 − cy)/H.
fn sensor(xml: &mut String, name: &str, f: &Frame) {
    let (l, u, d, o) = (-f.x_axis, -f.y_axis, f.forward, f.origin);
    let to_world = [[l.x, u.x, d.x, o.x], [l.y, u.y, d.y, o.y], [l.z, u.z, d.z, o.z], [0.0, 0.0, 0.0, 1.0]];
    let (w, h) = (f.width as f32, f.height as f32);
    let fov_y = 2.0 * (0.5 * h / f.fy).atan().to_degrees();
    if (f.fx - f.fy).abs() > 1e-4 * f.fy {
        let _ = writeln!(
            xml,
            "  <!-- fx = {} and fy = {} differ: Mitsuba's pixels are square, so the field of view follows fy -->",
            f.fx, f.fy
        );
    }
    let _ = writeln!(xml, "  <sensor type=\"perspective\" id=\"{}\">", escape(name));
    let _ = writeln!(xml, "    <string name=\"fov_axis\" value=\"y\"/>");
    let _ = writeln!(xml, "    <float name=\"fov\" value=\"{fov_y}\"/>");
    let _ =
        writeln!(xml, "    <float name=\"principal_point_offset_x\" value=\"{}\"/>", (0.5 * w - f.cx) / w);
    let _ =
        writeln!(xml, "    <float name=\"principal_point_offset_y\" value=\"{}\"/>", (0.5 * h - f.cy) / h);
    let _ = writeln!(
        xml,
        "    <transform name=\"to_world\"><matrix value=\"{}\"/></transform>",
        matrix(to_world)
    );
    let _ = writeln!(
        xml,
        "    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"$spp\"/></sampler>"
    );
    let _ = writeln!(
        xml,
        "    <film type=\"hdrfilm\"><integer name=\"width\" value=\"{}\"/><integer name=\"height\" value=\"{}\"/><rfilter type=\"box\"/><string name=\"pixel_format\" value=\"rgb\"/></film>",
        f.width, f.height
    );
    xml.push_str("  </sensor>\n");
}

/// A light as a Mitsuba emitter (directional lights travel along −direction).
fn emitter(e: &Emitter) -> String {
    let body = match e {
        Emitter::Point { position, intensity } => format!(
            "<emitter type=\"point\"><point name=\"position\" value=\"{}\"/><rgb name=\"intensity\" value=\"{}\"/></emitter>",
            triple(*position),
            triple(*intensity)
        ),
        Emitter::Directional { direction, irradiance } => format!(
            "<emitter type=\"directional\"><vector name=\"direction\" value=\"{}\"/><rgb name=\"irradiance\" value=\"{}\"/></emitter>",
            triple(-*direction),
            triple(*irradiance)
        ),
    };
    format!("<scene version=\"3.0.0\">\n  {body}\n</scene>\n")
}

fn bitmap(name: &str, file: &str) -> String {
    format!(
        "    <texture type=\"bitmap\" name=\"{name}\"><string name=\"filename\" value=\"{file}\"/><string name=\"filter_type\" value=\"nearest\"/><string name=\"wrap_mode\" value=\"clamp\"/><boolean name=\"raw\" value=\"true\"/></texture>\n"
    )
}

/// Writes the Mitsuba scene of `capture` with the maps in `estimate_dir` into `dir` (which the
/// caller stages and swaps in).
pub fn write(capture: &Capture, estimate_dir: &Path, dir: &Path) -> Result<MitsubaReport> {
    let scene = crate::scene::load_scene(capture)?;
    let tex = capture.desc.texture;
    // Read first: a bad or missing map fails before anything is written.
    let maps = crate::model::maps::ParamMaps::load(estimate_dir, tex.width, tex.height)?;
    if maps.lobe() != crate::model::lobe::Lobe::Ward {
        return Err(Error::invalid(
            estimate_dir.join("maps.json"),
            "these maps hold the coated GGX lobe; the Mitsuba scene's BSDF plugin (ward.py) renders \
             Ward maps only: estimate with --lobe ward for a Mitsuba scene, or use the glTF or --pbr \
             export, which hold the GGX lobe as it is",
        ));
    }
    std::fs::create_dir_all(dir.join("textures")).map_err(|e| Error::io(dir.join("textures"), e))?;
    std::fs::create_dir_all(dir.join("lights")).map_err(|e| Error::io(dir.join("lights"), e))?;
    for map in ["diffuse.exr", "specular.exr", "roughness.exr"] {
        let (from, to) = (estimate_dir.join(map), dir.join("textures").join(map));
        std::fs::copy(&from, &to).map_err(|e| Error::io(&from, e))?;
    }
    scene.mesh.save_obj(&dir.join("mesh.obj"))?;
    for (k, light) in capture.desc.lights.iter().enumerate() {
        write_atomic(&dir.join(format!("lights/light{k}.xml")), emitter(&light.emitter()).as_bytes())?;
    }
    let mut xml = String::from("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n");
    let _ = writeln!(
        xml,
        "<!-- {} -->",
        comment(&format!(
            "Written by gpu-reflect (export, Mitsuba 3): the capture {} with the maps of {}.\n     Render a shot with render.py (python render.py -h lists its options; it registers the Ward BSDF\n     of ward.py first); the parameters light (index of lights/light<K>.xml), spp and max_depth select the rest.",
            capture.root.display(),
            estimate_dir.display()
        ))
    );
    xml.push_str("<scene version=\"3.0.0\">\n  <default name=\"light\" value=\"0\"/>\n  <default name=\"spp\" value=\"64\"/>\n  <default name=\"max_depth\" value=\"8\"/>\n");
    xml.push_str(
        "  <integrator type=\"path\"><integer name=\"max_depth\" value=\"$max_depth\"/></integrator>\n",
    );
    for (name, cam) in &capture.desc.cameras {
        sensor(&mut xml, name, &Frame::new(cam));
    }
    xml.push_str("  <bsdf type=\"ward_texel\" id=\"ward\">\n");
    for (name, file) in [("diffuse", "diffuse"), ("specular", "specular"), ("roughness", "roughness")] {
        xml.push_str(&bitmap(name, &format!("textures/{file}.exr")));
    }
    xml.push_str("  </bsdf>\n");
    xml.push_str(
        "  <shape type=\"obj\"><string name=\"filename\" value=\"mesh.obj\"/><ref id=\"ward\"/></shape>\n",
    );
    xml.push_str("  <include filename=\"lights/light$light.xml\"/>\n</scene>\n");
    write_atomic(&dir.join("scene.xml"), xml.as_bytes())?;
    let shots: Vec<MitsubaShot> = capture
        .desc
        .shots
        .iter()
        .map(|s| MitsubaShot { camera: s.camera.clone(), light: s.light, image: s.image.clone() })
        .collect();
    let json = serde_json::to_string_pretty(&shots).expect("shots serialise");
    write_atomic(&dir.join("shots.json"), json.as_bytes())?;
    write_atomic(&dir.join("ward.py"), WARD_PY.as_bytes())?;
    write_atomic(&dir.join("render.py"), RENDER_PY.as_bytes())?;
    Ok(MitsubaReport {
        sensors: capture.desc.cameras.len(),
        lights: capture.desc.lights.len(),
        shots: shots.len(),
    })
}

/// `text` as an XML comment's body: a comment may not hold `--` nor end in `-` (XML 1.0 §2.5;
/// Python's and other strict parsers refuse it), so a path or flag that has them gets a space
/// between the dashes.
fn comment(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if c == '-' && out.ends_with('-') {
            out.push(' ');
        }
        out.push(c);
    }
    if out.ends_with('-') {
        out.push(' ');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::{Camera, Intrinsics};
    use glam::{Mat4, Vec3, Vec4};

    /// The numbers `sensor` writes for `name`, parsed back.
    fn parsed(xml: &str, name: &str) -> f32 {
        let at = xml.find(&format!("name=\"{name}\" value=\"")).expect(name) + name.len() + 15;
        xml[at..].split('"').next().unwrap().parse().unwrap()
    }

    /// Mitsuba 3's perspective sensor, as its `perspective_projection` and principal-point offset
    /// define it: film sample s ∈ [0, 1]² (x right, y down) shifted by the offset gives the
    /// camera-space direction ((1 − 2sx)·tan(fov_x/2), (1 − 2sy)·tan(fov_y/2), 1) in Mitsuba's
    /// camera axes (x left, y up, z forward), taken to the world by `to_world`.
    fn mitsuba_ray(xml: &str, w: u32, h: u32, px: u32, py: u32) -> Vec3 {
        let t = (parsed(xml, "fov").to_radians() / 2.0).tan();
        let aspect = w as f32 / h as f32;
        let sx = (px as f32 + 0.5) / w as f32 + parsed(xml, "principal_point_offset_x");
        let sy = (py as f32 + 0.5) / h as f32 + parsed(xml, "principal_point_offset_y");
        let local = Vec4::new((1.0 - 2.0 * sx) * t * aspect, (1.0 - 2.0 * sy) * t, 1.0, 0.0);
        let at = xml.find("<matrix value=\"").unwrap() + 15;
        let m: Vec<f32> =
            xml[at..].split('"').next().unwrap().split(' ').map(|v| v.parse().unwrap()).collect();
        let to_world = Mat4::from_cols_array(&m.try_into().unwrap()).transpose();
        (to_world * local).truncate().normalize()
    }

    #[test]
    fn a_comment_holds_no_double_dash_and_ends_in_none() {
        for text in ["export --mitsuba", "a---b", "/tmp/x--y/", "ends-", "--"] {
            let c = comment(text);
            assert!(!c.contains("--") && !c.ends_with('-'), "{text:?} gave {c:?}");
            assert_eq!(c.replace(' ', ""), text.replace(' ', ""), "{text:?} gave {c:?}");
        }
    }

    #[test]
    fn sensors_give_the_capture_formats_rays() {
        // A COLMAP-style camera with its principal point off centre, and a version-1 one.
        let r = glam::DMat3::from_euler(glam::EulerRot::YXZ, 0.4, -0.3, 0.1);
        let t = glam::DVec3::new(0.1, -0.2, 1.5);
        let row = |i: usize| [r.row(i).x, r.row(i).y, r.row(i).z, t[i]];
        let colmap = Camera {
            world_to_camera: Some([row(0), row(1), row(2)]),
            intrinsics: Some(Intrinsics { fx: 410.0, fy: 410.0, cx: 171.3, cy: 109.8 }),
            width: 320,
            height: 240,
            ..Default::default()
        };
        let v1 = Camera {
            origin: Some([0.2, 0.3, 1.1]),
            target: Some([0.0, 0.0, 0.0]),
            up: Some([0.0, 1.0, 0.0]),
            fov_y_deg: Some(35.0),
            width: 64,
            height: 48,
            ..Default::default()
        };
        for cam in [colmap, v1] {
            let frame = Frame::new(&cam);
            let mut xml = String::new();
            sensor(&mut xml, "cam", &frame);
            for (px, py) in
                [(0, 0), (cam.width - 1, 0), (cam.width / 3, cam.height - 1), (cam.width / 2, cam.height / 2)]
            {
                let (ours, theirs) = (frame.ray(px, py), mitsuba_ray(&xml, cam.width, cam.height, px, py));
                assert!(ours.angle_between(theirs) < 1e-4, "pixel ({px}, {py}): {ours} vs {theirs}\n{xml}");
            }
        }
    }

    #[test]
    fn directional_lights_travel_toward_the_object() {
        let e = Emitter::Directional { direction: Vec3::new(0.0, 0.6, 0.8), irradiance: Vec3::ONE };
        assert!(emitter(&e).contains("name=\"direction\" value=\"-0, -0.6, -0.8\""), "{}", emitter(&e));
    }
}
