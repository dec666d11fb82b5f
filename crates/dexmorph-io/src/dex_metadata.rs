//! The metadata block of a `.dex` file: where the grid came from and how it was made.
//!
//! Stored as one UTF-8 JSON object with the keys `tool`, `source`, `units`, `scene`,
//! `operations` and `parameters` (see `docs/dex-format.md`). Writers store every key but
//! `scene`, which only a grid sampled from a scene has (so that other files stay readable by
//! readers older than the key); readers accept a missing key as its default and refuse keys
//! they do not know, values of the wrong type and numbers that are not finite.

use serde_json::{json, Map, Value};

/// What a `.dex` file records about its grid besides the arrays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DexMetadata {
    /// The program and version that wrote the file, e.g. `"dexmorph 0.1.0"`.
    pub tool: String,
    /// The name of the file the solid was first sampled from (a mesh or a scene), if known.
    pub source: Option<String>,
    /// The unit of every length (`"millimeter"` for 3MF input); `None` when the lengths are in
    /// the source file's own, unnamed unit.
    pub units: Option<String>,
    /// The scene document the solid was sampled from, when it was (compact JSON text, as
    /// [`crate::ParsedScene::text`]): the first step of its history.
    pub scene: Option<String>,
    /// The operations applied since the solid was sampled, in the order they ran.
    pub operations: Vec<DexOperation>,
    /// The creation parameters (resolution, direction, shape, ...) and anything else the writer
    /// wants to keep, as a JSON object.
    pub parameters: Map<String, Value>,
}

/// One morphological operation in the history of a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct DexOperation {
    /// Its name, e.g. `"dilate"`, `"erode"`, `"open"`, `"close"`, `"segment-dilate"`.
    pub op: String,
    /// The radius it ran at, in the units of the grid.
    pub radius: f64,
    /// The generators of the zonotope it used (empty for radius 0); a segment operation along
    /// the rays has the one generator `radius * direction`.
    pub generators: Vec<[f64; 3]>,
}

const KEYS: [&str; 6] = ["tool", "source", "units", "scene", "operations", "parameters"];
const OPERATION_KEYS: [&str; 3] = ["op", "radius", "generators"];

impl DexMetadata {
    /// The metadata as the JSON object a `.dex` file stores, every key present but `scene`,
    /// which is there when the grid was sampled from a scene. Fails on a number that is not
    /// finite (JSON cannot hold it), naming where it is.
    pub fn to_json(&self) -> Result<Value, String> {
        let mut operations = Vec::with_capacity(self.operations.len());
        for (k, op) in self.operations.iter().enumerate() {
            let finite =
                op.radius.is_finite() && op.generators.iter().flatten().all(|c| c.is_finite());
            if !finite {
                return Err(format!("operation {k} ({}) has a number that is not finite", op.op));
            }
            operations.push(json!({"op": op.op, "radius": op.radius, "generators": op.generators}));
        }
        let mut object = json!({
            "tool": self.tool,
            "source": self.source,
            "units": self.units,
            "operations": operations,
            "parameters": self.parameters,
        });
        if let (Some(scene), Some(map)) = (&self.scene, object.as_object_mut()) {
            map.insert("scene".into(), json!(scene));
        }
        Ok(object)
    }

    /// Metadata from a JSON object: missing keys take their defaults; unknown keys, values of
    /// the wrong type and numbers that are not finite are errors naming the key.
    pub fn from_json(value: &Value) -> Result<DexMetadata, String> {
        let object = value.as_object().ok_or("metadata must be a JSON object")?;
        if let Some(key) = object.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(format!(
                "unknown metadata key '{key}' (expected {}; keep other values under 'parameters')",
                KEYS.join(", ")
            ));
        }
        let tool = match object.get("tool") {
            None => String::new(),
            Some(v) => v.as_str().ok_or("metadata 'tool' must be a string")?.to_owned(),
        };
        let source = optional_string(object, "source")?;
        let units = optional_string(object, "units")?;
        let scene = optional_string(object, "scene")?;
        let operations = match object.get("operations") {
            None | Some(Value::Null) => Vec::new(),
            Some(Value::Array(list)) => {
                list.iter().enumerate().map(|(k, v)| operation(k, v)).collect::<Result<_, _>>()?
            }
            Some(_) => return Err("metadata 'operations' must be a list".into()),
        };
        let parameters = match object.get("parameters") {
            None | Some(Value::Null) => Map::new(),
            Some(Value::Object(m)) => m.clone(),
            Some(_) => return Err("metadata 'parameters' must be an object".into()),
        };
        Ok(DexMetadata { tool, source, units, scene, operations, parameters })
    }
}

fn optional_string(object: &Map<String, Value>, key: &str) -> Result<Option<String>, String> {
    match object.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Ok(Some(s.clone())),
        Some(_) => Err(format!("metadata '{key}' must be a string or null")),
    }
}

fn operation(k: usize, value: &Value) -> Result<DexOperation, String> {
    let object = value.as_object().ok_or_else(|| format!("operation {k} must be an object"))?;
    if let Some(key) = object.keys().find(|key| !OPERATION_KEYS.contains(&key.as_str())) {
        return Err(format!(
            "operation {k} has the unknown key '{key}' (expected {})",
            OPERATION_KEYS.join(", ")
        ));
    }
    let op = object
        .get("op")
        .and_then(Value::as_str)
        .ok_or_else(|| format!("operation {k} needs an 'op' string"))?
        .to_owned();
    let radius = object
        .get("radius")
        .and_then(Value::as_f64)
        .filter(|r| r.is_finite())
        .ok_or_else(|| format!("operation {k} needs a finite 'radius' number"))?;
    let generators = match object.get("generators") {
        None | Some(Value::Null) => Vec::new(),
        Some(Value::Array(list)) => list
            .iter()
            .map(|g| {
                let c: Option<Vec<f64>> = g
                    .as_array()
                    .and_then(|c| c.iter().map(|x| x.as_f64().filter(|x| x.is_finite())).collect());
                match c.as_deref() {
                    Some(&[x, y, z]) => Ok([x, y, z]),
                    _ => Err(format!("operation {k} has a generator that is not 3 finite numbers")),
                }
            })
            .collect::<Result<_, _>>()?,
        Some(_) => return Err(format!("operation {k} 'generators' must be a list")),
    };
    Ok(DexOperation { op, radius, generators })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> DexMetadata {
        let mut parameters = Map::new();
        parameters.insert("resolution".into(), json!(0.05));
        parameters.insert("direction".into(), json!([0.0, 0.0, 1.0]));
        DexMetadata {
            tool: "dexmorph 0.1.0".into(),
            source: Some("part.stl".into()),
            units: Some("millimeter".into()),
            scene: Some(r#"{"dilate":{"mesh":"part.stl"},"radius":0.5}"#.into()),
            operations: vec![
                DexOperation {
                    op: "dilate".into(),
                    radius: 0.5,
                    generators: vec![[0.5, 0.0, 0.0]],
                },
                DexOperation { op: "erode".into(), radius: 0.0, generators: vec![] },
            ],
            parameters,
        }
    }

    #[test]
    fn json_round_trip_is_exact() {
        let m = sample();
        let text = m.to_json().unwrap().to_string();
        let back = DexMetadata::from_json(&serde_json::from_str(&text).unwrap()).unwrap();
        assert_eq!(back, m);
        assert_eq!(DexMetadata::from_json(&json!({})).unwrap(), DexMetadata::default());
    }

    #[test]
    fn only_a_grid_from_a_scene_stores_the_scene_key() {
        let mut m = sample();
        assert!(m.to_json().unwrap()["scene"].is_string());
        m.scene = None;
        let stored = m.to_json().unwrap();
        let keys: Vec<&String> = stored.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["operations", "parameters", "source", "tool", "units"]);
        let back = DexMetadata::from_json(&json!({"scene": null})).unwrap();
        assert_eq!(back.scene, None);
    }

    #[test]
    fn bad_metadata_is_named() {
        let cases = [
            (json!([1]), "must be a JSON object"),
            (json!({"author": "me"}), "unknown metadata key 'author'"),
            (json!({"tool": 3}), "'tool' must be a string"),
            (json!({"units": [1]}), "'units' must be a string or null"),
            (json!({"scene": {"mesh": "a.stl"}}), "'scene' must be a string or null"),
            (json!({"operations": {}}), "'operations' must be a list"),
            (json!({"operations": [{"op": "dilate"}]}), "operation 0 needs a finite 'radius'"),
            (json!({"operations": [{"radius": 1}]}), "operation 0 needs an 'op' string"),
            (json!({"operations": [{"op": "x", "radius": 1, "r": 2}]}), "unknown key 'r'"),
            (
                json!({"operations": [{"op": "x", "radius": 1, "generators": [[1, 2]]}]}),
                "not 3 finite numbers",
            ),
            (json!({"parameters": 1}), "'parameters' must be an object"),
        ];
        for (value, needle) in cases {
            let err = DexMetadata::from_json(&value).unwrap_err();
            assert!(err.contains(needle), "{value}: {err}");
        }
        let mut m = sample();
        m.operations[0].generators[0][1] = f64::NAN;
        assert!(m.to_json().unwrap_err().contains("operation 0 (dilate)"));
    }
}
