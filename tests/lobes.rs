//! The lobe a map set holds: `maps.json` written and read back, refused when it names what this
//! version does not know, and `estimate --lobe auto` choosing by held-out lights: the coated
//! lobe on rough plastics rendered by the independent path tracer (a ball, and a fold whose
//! interreflections must be taken out first), Ward on a Ward paint.

mod common;

use gpu_reflect::model::lobe::Lobe;
use gpu_reflect::model::maps::{read_lobe, ParamMaps};
use gpu_reflect::truth::synth::{self, SynthOptions};
use std::process::Command;

#[test]
fn maps_json_says_which_lobe_the_maps_hold() {
    let dir = common::fresh_dir("lobes-maps-json");
    std::fs::create_dir_all(&dir).unwrap();
    let coat = ParamMaps::uniform(4, 4, [0.5, 0.4, 0.3], 0.9, 0.1).with_lobe(Lobe::Ggx { ior: 1.6 });
    coat.save(&dir).unwrap();
    let back = ParamMaps::load(&dir, 4, 4).unwrap();
    assert_eq!(back.lobe(), Lobe::Ggx { ior: 1.6 });
    assert_eq!(back, coat);
    // Without maps.json: Ward, as the contract's first version.
    std::fs::remove_file(dir.join("maps.json")).unwrap();
    assert_eq!(ParamMaps::load(&dir, 4, 4).unwrap().lobe(), Lobe::Ward);
    // A lobe this version does not know, or a coat without its index: refused, naming the file.
    for bad in [
        r#"{"format": "gpu-reflect/maps@2", "lobe": "beckmann"}"#,
        r#"{"format": "gpu-reflect/maps@2", "lobe": "ggx"}"#,
        r#"{"format": "gpu-reflect/maps@2", "lobe": "ggx", "ior": 0.5}"#,
        r#"{"format": "gpu-reflect/maps@9", "lobe": "ward"}"#,
        "not json",
    ] {
        std::fs::write(dir.join("maps.json"), bad).unwrap();
        let e = read_lobe(&dir.join("maps.json")).unwrap_err().to_string();
        assert!(e.contains("maps.json"), "{bad}: {e}");
        assert!(ParamMaps::load(&dir, 4, 4).is_err(), "{bad} was read");
    }
}

/// `--lobe auto` on `scene` (`image` pixels a side) with the estimate's last `method`:
/// report.json's lobe and scores.
fn auto_choice(scene: &str, image: u32, method: &str) -> (String, f64, f64) {
    let dir = common::fresh_dir(&format!("lobes-{scene}-{method}"));
    let opts = SynthOptions { size: 32, image, spp: 16, ..Default::default() };
    synth::write_capture(scene, &dir.join("capture"), &opts, |_, _| {}).unwrap();
    let out = dir.join("estimate");
    let run = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["estimate", "--method", method, "--lobe", "auto", "--json", "--out"])
        .arg(&out)
        .arg(dir.join("capture"))
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let lobe = &report["lobe"];
    let maps_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("maps.json")).unwrap()).unwrap();
    assert_eq!(maps_json["lobe"], lobe["model"], "maps.json and report.json disagree");
    (
        lobe["model"].as_str().unwrap().to_string(),
        lobe["scores"]["ward"].as_f64().unwrap(),
        lobe["scores"]["ggx"].as_f64().unwrap(),
    )
}

#[test]
fn auto_keeps_the_coat_on_a_rough_plastic() {
    let (model, ward, ggx) = auto_choice("plastic-ball", 64, "local");
    assert_eq!(model, "ggx", "Ward {ward}, coated {ggx}");
    // The coat predicts the held-out lights clearly better (the look-alike: 3.6% against 2.0%).
    assert!(ggx < 0.8 * ward, "Ward {ward}, coated {ggx}");
}

#[test]
fn auto_keeps_ward_on_a_ward_paint() {
    let (model, ward, ggx) = auto_choice("ball", 64, "local");
    assert_eq!(model, "ward", "Ward {ward}, coated {ggx}");
    assert!(ward < ggx, "Ward {ward}, coated {ggx}");
}

/// On a concave plastic the choice waits for Method II's interreflected light: by Method I alone
/// (where the light that neither lobe explains decides) Ward would win, 11.2% against 11.8%.
#[test]
fn auto_keeps_the_coat_on_a_concave_plastic() {
    let (model, ward, ggx) = auto_choice("fold-plastic", 48, "radiosity");
    assert_eq!(model, "ggx", "Ward {ward}, coated {ggx}");
    assert!(ggx < ward, "Ward {ward}, coated {ggx}");
}
