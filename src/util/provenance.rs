//! Who made a result: every JSON output carries its `format` and a `provenance` block (the tool,
//! its version and commit, the command line, the seed and the adapter), so that a file found
//! later says which run wrote it.

use serde::{Deserialize, Serialize};

/// The commit the binary was built from (`git rev-parse HEAD` at build time, with `-dirty` when
/// the tree had changes; `unknown` outside a git checkout).
pub const COMMIT: &str = env!("GPU_REFLECT_COMMIT");

/// The run that wrote a result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Always `gpu-reflect`.
    pub tool: String,
    /// The tool's version (Cargo's).
    pub version: String,
    /// The commit it was built from ([`COMMIT`]).
    pub commit: String,
    /// The command line of the process, program first.
    pub command_line: Vec<String>,
    /// The random seed of its photon tracing, where it traced photons.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u32>,
    /// The adapter it ran on, where it used one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adapter: Option<String>,
}

impl Provenance {
    /// This process's, with its seed and adapter where it has them.
    pub fn of_this_run(seed: Option<u32>, adapter: Option<String>) -> Provenance {
        Provenance {
            tool: env!("CARGO_PKG_NAME").to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            commit: COMMIT.to_string(),
            command_line: std::env::args().collect(),
            seed,
            adapter,
        }
    }
}

/// `value` (serialising to a JSON object) with `format` and `provenance` added; a value that is
/// not an object is put under `result`.
pub fn stamped(format: &str, value: &impl Serialize, provenance: &Provenance) -> serde_json::Value {
    let value = serde_json::to_value(value).unwrap_or(serde_json::Value::Null);
    let mut map = match value {
        serde_json::Value::Object(map) => map,
        other => {
            let mut map = serde_json::Map::new();
            map.insert("result".into(), other);
            map
        }
    };
    map.insert("format".into(), format.into());
    map.insert("provenance".into(), serde_json::to_value(provenance).unwrap_or_default());
    serde_json::Value::Object(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stamped_value_keeps_its_fields_and_says_who_made_it() {
        let p = Provenance::of_this_run(Some(7), None);
        let v = stamped("gpu-reflect/test@1", &serde_json::json!({"a": 1}), &p);
        assert_eq!(v["a"], 1);
        assert_eq!(v["format"], "gpu-reflect/test@1");
        assert_eq!(v["provenance"]["tool"], "gpu-reflect");
        assert_eq!(v["provenance"]["version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(v["provenance"]["seed"], 7);
        assert!(v["provenance"].get("adapter").is_none());
        assert!(!v["provenance"]["command_line"].as_array().unwrap().is_empty());
        let list = stamped("gpu-reflect/test@1", &[1, 2], &p);
        assert_eq!(list["result"], serde_json::json!([1, 2]));
        let back: Provenance = serde_json::from_value(v["provenance"].clone()).unwrap();
        assert_eq!(back, p);
    }
}
