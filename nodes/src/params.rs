//! Node parameters as ROS 2 has them: declared with a descriptor (type, range, unit in the
//! description), read from `--params-file` and `-p`, validated on every set (a refused set
//! changes nothing and says why), and served by the six `rcl_interfaces` parameter services.
//!
//! ros2-client's own parameter server describes a parameter by its value only (no description,
//! no range), so the suite serves the six services itself from [`Params`].

use std::collections::BTreeMap;
use std::sync::Mutex;

use ros2_client::parameters::raw;
use ros2_client::ParameterValue;

use crate::NodeError;

/// The type and valid values of a parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    Bool,
    /// An integer in `[min, max]`.
    Integer {
        min: i64,
        max: i64,
    },
    /// A finite double in `[min, max]` (an open end when `*_open`).
    Double {
        min: f64,
        min_open: bool,
        max: f64,
        max_open: bool,
    },
    /// A string, one of `choices` when given (empty: any non-empty string, or any string at all
    /// with `allow_empty`).
    String {
        choices: &'static [&'static str],
        allow_empty: bool,
    },
    /// A list of non-empty strings.
    StringArray,
}

impl Kind {
    /// A double in the closed range `[min, max]`.
    pub const fn closed(min: f64, max: f64) -> Kind {
        Kind::Double {
            min,
            min_open: false,
            max,
            max_open: false,
        }
    }
    /// A double in `(min, max]`.
    pub const fn positive_up_to(min: f64, max: f64) -> Kind {
        Kind::Double {
            min,
            min_open: true,
            max,
            max_open: false,
        }
    }

    fn ptype(&self) -> u8 {
        match self {
            Kind::Bool => raw::ParameterType::BOOL,
            Kind::Integer { .. } => raw::ParameterType::INTEGER,
            Kind::Double { .. } => raw::ParameterType::DOUBLE,
            Kind::String { .. } => raw::ParameterType::STRING,
            Kind::StringArray => raw::ParameterType::STRING_ARRAY,
        }
    }

    fn type_name(&self) -> &'static str {
        match self {
            Kind::Bool => "bool",
            Kind::Integer { .. } => "integer",
            Kind::Double { .. } => "double",
            Kind::String { .. } => "string",
            Kind::StringArray => "string array",
        }
    }

    /// The valid range in words, for error messages.
    pub fn range_text(&self) -> String {
        match self {
            Kind::Bool => "true or false".into(),
            Kind::Integer { min, max } => format!("[{min}, {max}]"),
            Kind::Double {
                min,
                min_open,
                max,
                max_open,
            } => format!(
                "{}{min}, {max}{}",
                if *min_open { "(" } else { "[" },
                if *max_open { ")" } else { "]" }
            ),
            Kind::String {
                allow_empty: true, ..
            } => "a string (empty: none)".into(),
            Kind::String { choices: [], .. } => "a non-empty string".into(),
            Kind::String { choices, .. } => format!("one of {}", choices.join(", ")),
            Kind::StringArray => "a list of non-empty strings".into(),
        }
    }
}

/// One declared parameter.
#[derive(Debug, Clone)]
pub struct ParamSpec {
    pub name: &'static str,
    pub default: ParameterValue,
    /// What it is, with its unit.
    pub description: &'static str,
    pub kind: Kind,
    /// Set once at start-up (files, `-p`); a `ros2 param set` is refused.
    pub read_only: bool,
}

impl ParamSpec {
    pub fn double(name: &'static str, default: f64, kind: Kind, description: &'static str) -> Self {
        ParamSpec {
            name,
            default: ParameterValue::Double(default),
            description,
            kind,
            read_only: false,
        }
    }
    pub fn string(
        name: &'static str,
        default: &str,
        choices: &'static [&'static str],
        description: &'static str,
    ) -> Self {
        ParamSpec {
            name,
            default: ParameterValue::String(default.to_string()),
            description,
            kind: Kind::String {
                choices,
                allow_empty: false,
            },
            read_only: false,
        }
    }

    /// A string parameter that may be empty (its default: empty means none).
    pub fn optional_string(name: &'static str, description: &'static str) -> Self {
        ParamSpec {
            name,
            default: ParameterValue::String(String::new()),
            description,
            kind: Kind::String {
                choices: &[],
                allow_empty: true,
            },
            read_only: false,
        }
    }
    pub fn integer(
        name: &'static str,
        default: i64,
        min: i64,
        max: i64,
        description: &'static str,
    ) -> Self {
        ParamSpec {
            name,
            default: ParameterValue::Integer(default),
            description,
            kind: Kind::Integer { min, max },
            read_only: false,
        }
    }
    pub fn boolean(name: &'static str, default: bool, description: &'static str) -> Self {
        ParamSpec {
            name,
            default: ParameterValue::Boolean(default),
            description,
            kind: Kind::Bool,
            read_only: false,
        }
    }
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }

    /// Checks `value` against the type and range; the error names the parameter and the range.
    pub fn check(&self, value: &ParameterValue) -> Result<(), String> {
        let bad = |why: String| Err(format!("parameter '{}': {why}", self.name));
        match (&self.kind, value) {
            (Kind::Bool, ParameterValue::Boolean(_)) => Ok(()),
            (Kind::Integer { min, max }, ParameterValue::Integer(v)) => {
                if v >= min && v <= max {
                    Ok(())
                } else {
                    bad(format!(
                        "{v} is outside the valid range {}",
                        self.kind.range_text()
                    ))
                }
            }
            (
                Kind::Double {
                    min,
                    min_open,
                    max,
                    max_open,
                },
                ParameterValue::Double(v),
            ) => {
                let lo = if *min_open { v > min } else { v >= min };
                let hi = if *max_open { v < max } else { v <= max };
                if v.is_finite() && lo && hi {
                    Ok(())
                } else {
                    bad(format!(
                        "{v} is outside the valid range {}",
                        self.kind.range_text()
                    ))
                }
            }
            (
                Kind::String {
                    choices,
                    allow_empty,
                },
                ParameterValue::String(s),
            ) => {
                if (s.is_empty() && !allow_empty)
                    || (!s.is_empty() && !choices.is_empty() && !choices.contains(&s.as_str()))
                {
                    bad(format!("'{s}' is not {}", self.kind.range_text()))
                } else {
                    Ok(())
                }
            }
            (Kind::StringArray, ParameterValue::StringArray(a)) => {
                if a.iter().any(|s| s.is_empty()) {
                    bad("an entry is empty".into())
                } else {
                    Ok(())
                }
            }
            (kind, v) => bad(format!(
                "wrong type: expected {}, got {}",
                kind.type_name(),
                value_type_name(v)
            )),
        }
    }

    fn descriptor(&self) -> raw::ParameterDescriptor {
        let (fr, ir) = match self.kind {
            Kind::Double { min, max, .. } => (
                vec![raw::FloatingPointRange {
                    from_value: min,
                    to_value: max,
                    step: 0.0,
                }],
                vec![],
            ),
            Kind::Integer { min, max } => (
                vec![],
                vec![raw::IntegerRange {
                    from_value: min,
                    to_value: max,
                    step: 0,
                }],
            ),
            _ => (vec![], vec![]),
        };
        raw::ParameterDescriptor {
            name: self.name.to_string(),
            r#type: self.kind.ptype(),
            description: self.description.to_string(),
            additional_constraints: format!("valid: {}", self.kind.range_text()),
            read_only: self.read_only,
            dynamic_typing: false,
            floating_point_range: fr,
            integer_range: ir,
        }
    }
}

fn value_type_name(v: &ParameterValue) -> &'static str {
    match v {
        ParameterValue::NotSet => "not set",
        ParameterValue::Boolean(_) => "bool",
        ParameterValue::Integer(_) => "integer",
        ParameterValue::Double(_) => "double",
        ParameterValue::String(_) => "string",
        ParameterValue::ByteArray(_) => "byte array",
        ParameterValue::BooleanArray(_) => "bool array",
        ParameterValue::IntegerArray(_) => "integer array",
        ParameterValue::DoubleArray(_) => "double array",
        ParameterValue::StringArray(_) => "string array",
    }
}

/// A check across parameters (for example `min_position < max_position`), run on the values a
/// set would produce.
pub type CrossCheck = Box<dyn Fn(&Values) -> Result<(), String> + Send + Sync>;

/// Parameter values by name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Values(pub BTreeMap<String, ParameterValue>);

impl Values {
    pub fn f64(&self, name: &str) -> f64 {
        match self.0.get(name) {
            Some(ParameterValue::Double(v)) => *v,
            Some(ParameterValue::Integer(v)) => *v as f64,
            _ => f64::NAN,
        }
    }
    pub fn i64(&self, name: &str) -> i64 {
        match self.0.get(name) {
            Some(ParameterValue::Integer(v)) => *v,
            _ => 0,
        }
    }
    pub fn bool(&self, name: &str) -> bool {
        matches!(self.0.get(name), Some(ParameterValue::Boolean(true)))
    }
    pub fn string(&self, name: &str) -> String {
        match self.0.get(name) {
            Some(ParameterValue::String(s)) => s.clone(),
            _ => String::new(),
        }
    }
}

/// The declared parameters of a node and their current values.
pub struct Params {
    specs: Vec<ParamSpec>,
    values: Mutex<Values>,
    cross_check: Option<CrossCheck>,
    changed: tokio::sync::watch::Sender<u64>,
}

/// The parameter every node declares: run on `/clock` (the suite's default: the simulation is the
/// clock; a deployment on hardware sets it false).
pub fn use_sim_time_spec() -> ParamSpec {
    ParamSpec::boolean(
        "use_sim_time",
        true,
        "Run on /clock (rosgraph_msgs/msg/Clock) from gripper_sim instead of the wall clock",
    )
    .read_only()
}

impl Params {
    /// Declares `specs` with their defaults, then applies the node's entries of `files` (in
    /// order) and the `-p` overrides; any invalid value is an error naming the parameter.
    pub fn declare(
        mut specs: Vec<ParamSpec>,
        cross_check: Option<CrossCheck>,
        fully_qualified_node: &str,
        files: &[String],
        overrides: &[(String, String)],
    ) -> Result<Params, NodeError> {
        if !specs.iter().any(|s| s.name == "use_sim_time") {
            specs.push(use_sim_time_spec());
        }
        let mut values = Values::default();
        for s in &specs {
            values.0.insert(s.name.to_string(), s.default.clone());
        }
        let mut given: Vec<(String, ParameterValue, String)> = Vec::new();
        for file in files {
            for (name, value) in read_params_file(file, fully_qualified_node)? {
                given.push((name, value, format!("--params-file {file}")));
            }
        }
        for (name, text) in overrides {
            let value = yaml_to_value(
                &serde_yaml_ng::from_str(text)
                    .unwrap_or(serde_yaml_ng::Value::String(text.clone())),
            )
            .ok_or_else(|| {
                NodeError::Parameter(format!("-p {name}:={text}: not a parameter value"))
            })?;
            given.push((name.clone(), value, "-p".into()));
        }
        for (name, value, source) in given {
            let Some(spec) = specs.iter().find(|s| s.name == name) else {
                // As rclcpp does for undeclared overrides: not an error (scene files carry
                // scene blocks that other readers use), but said.
                crate::eprint_line!(
                    "[{fully_qualified_node}] ignoring undeclared parameter '{name}' ({source})"
                );
                continue;
            };
            // Files and the command line write 1 for 1.0: take it for a double parameter.
            let value = match (&spec.kind, value) {
                (Kind::Double { .. }, ParameterValue::Integer(i)) => {
                    ParameterValue::Double(i as f64)
                }
                (_, v) => v,
            };
            spec.check(&value)
                .map_err(|e| NodeError::Parameter(format!("{e} (from {source})")))?;
            values.0.insert(name, value);
        }
        if let Some(check) = &cross_check {
            check(&values).map_err(NodeError::Parameter)?;
        }
        let (changed, _) = tokio::sync::watch::channel(0);
        Ok(Params {
            specs,
            values: Mutex::new(values),
            cross_check,
            changed,
        })
    }

    /// A snapshot of every value.
    pub fn values(&self) -> Values {
        self.values.lock().unwrap().clone()
    }

    /// Notified after every accepted change (the counter of changes).
    pub fn subscribe(&self) -> tokio::sync::watch::Receiver<u64> {
        self.changed.subscribe()
    }

    pub fn names(&self) -> Vec<String> {
        self.specs.iter().map(|s| s.name.to_string()).collect()
    }

    fn spec(&self, name: &str) -> Option<&ParamSpec> {
        self.specs.iter().find(|s| s.name == name)
    }

    /// Sets several parameters at once: all are checked (each, then across) before any changes.
    pub fn set_all(&self, changes: &[(String, ParameterValue)]) -> Result<(), String> {
        let mut values = self.values.lock().unwrap();
        let mut next = values.clone();
        for (name, value) in changes {
            let spec = self
                .spec(name)
                .ok_or_else(|| format!("parameter '{name}' is not declared by this node"))?;
            if spec.read_only {
                return Err(format!("parameter '{name}' is read-only"));
            }
            spec.check(value)?;
            next.0.insert(name.clone(), value.clone());
        }
        if let Some(check) = &self.cross_check {
            check(&next)?;
        }
        *values = next;
        drop(values);
        self.changed.send_modify(|n| *n += 1);
        Ok(())
    }

    pub(crate) fn get_raw(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        let values = self.values.lock().unwrap();
        names
            .iter()
            .map(|n| {
                values
                    .0
                    .get(n)
                    .cloned()
                    .unwrap_or(ParameterValue::NotSet)
                    .into()
            })
            .collect()
    }

    pub(crate) fn types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| {
                self.spec(n)
                    .map_or(raw::ParameterType::NOT_SET, |s| s.kind.ptype())
            })
            .collect()
    }

    pub(crate) fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names
            .iter()
            .map(|n| {
                self.spec(n).map_or_else(
                    || raw::ParameterDescriptor {
                        name: n.clone(),
                        r#type: raw::ParameterType::NOT_SET,
                        description: String::new(),
                        additional_constraints: String::new(),
                        read_only: false,
                        dynamic_typing: false,
                        floating_point_range: vec![],
                        integer_range: vec![],
                    },
                    ParamSpec::descriptor,
                )
            })
            .collect()
    }

    /// `list_parameters`: names under any of `prefixes` (all when empty), at most `depth` levels
    /// below the prefix (0: unlimited).
    pub(crate) fn list(&self, prefixes: &[String], depth: u64) -> (Vec<String>, Vec<String>) {
        let mut names = Vec::new();
        let mut found_prefixes = Vec::new();
        for s in &self.specs {
            let name = s.name;
            let rel_depth = |rest: &str| rest.matches('.').count() as u64 + 1;
            let ok = if prefixes.is_empty() {
                depth == 0 || rel_depth(name) <= depth
            } else {
                prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(&format!("{p}."))
                            .is_some_and(|rest| depth == 0 || rel_depth(rest) <= depth)
                })
            };
            if ok {
                names.push(name.to_string());
                if let Some((prefix, _)) = name.rsplit_once('.') {
                    if !found_prefixes.iter().any(|p| p == prefix) {
                        found_prefixes.push(prefix.to_string());
                    }
                }
            }
        }
        (names, found_prefixes)
    }
}

/// Converts a YAML scalar or homogeneous sequence to a parameter value.
pub fn yaml_to_value(v: &serde_yaml_ng::Value) -> Option<ParameterValue> {
    use serde_yaml_ng::Value as Y;
    Some(match v {
        Y::Bool(b) => ParameterValue::Boolean(*b),
        Y::Number(n) if n.is_i64() => ParameterValue::Integer(n.as_i64()?),
        Y::Number(n) => ParameterValue::Double(n.as_f64()?),
        Y::String(s) => ParameterValue::String(s.clone()),
        Y::Sequence(items) => {
            let vals: Option<Vec<ParameterValue>> = items.iter().map(yaml_to_value).collect();
            let vals = vals?;
            match vals.first() {
                None => ParameterValue::StringArray(vec![]),
                Some(ParameterValue::Boolean(_)) => ParameterValue::BooleanArray(
                    vals.iter()
                        .map(|v| match v {
                            ParameterValue::Boolean(b) => Some(*b),
                            _ => None,
                        })
                        .collect::<Option<_>>()?,
                ),
                Some(ParameterValue::Integer(_)) => ParameterValue::IntegerArray(
                    vals.iter()
                        .map(|v| match v {
                            ParameterValue::Integer(b) => Some(*b),
                            _ => None,
                        })
                        .collect::<Option<_>>()?,
                ),
                Some(ParameterValue::Double(_)) => ParameterValue::DoubleArray(
                    vals.iter()
                        .map(|v| match v {
                            ParameterValue::Double(b) => Some(*b),
                            ParameterValue::Integer(i) => Some(*i as f64),
                            _ => None,
                        })
                        .collect::<Option<_>>()?,
                ),
                Some(ParameterValue::String(_)) => ParameterValue::StringArray(
                    vals.iter()
                        .map(|v| match v {
                            ParameterValue::String(b) => Some(b.clone()),
                            _ => None,
                        })
                        .collect::<Option<_>>()?,
                ),
                _ => return None,
            }
        }
        _ => return None,
    })
}

/// The parameters a ROS 2 parameter file gives node `fqn` (`/ns/name`): entries under `/**`,
/// `name`, `/ns/name` and `/**/name`, nested maps flattened with `.`, later entries winning.
pub fn read_params_file(path: &str, fqn: &str) -> Result<Vec<(String, ParameterValue)>, NodeError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| NodeError::Parameter(format!("--params-file {path}: {e}")))?;
    let doc: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text)
        .map_err(|e| NodeError::Parameter(format!("--params-file {path}: {e}")))?;
    let Some(map) = doc.as_mapping() else {
        return Err(NodeError::Parameter(format!(
            "--params-file {path}: expected a mapping of node names"
        )));
    };
    let base = fqn.rsplit('/').next().unwrap_or(fqn);
    let mut out = Vec::new();
    for (key, node) in map {
        let key = key.as_str().unwrap_or_default();
        let key_abs = if key.starts_with('/') {
            key.to_string()
        } else {
            format!("/{key}")
        };
        let matches = key == "/**" || key == base || key_abs == fqn || key == format!("/**/{base}");
        if !matches {
            continue;
        }
        let Some(params) = node.get("ros__parameters") else {
            return Err(NodeError::Parameter(format!(
                "--params-file {path}: entry '{key}' has no ros__parameters"
            )));
        };
        flatten("", params, &mut out, path)?;
    }
    Ok(out)
}

fn flatten(
    prefix: &str,
    v: &serde_yaml_ng::Value,
    out: &mut Vec<(String, ParameterValue)>,
    path: &str,
) -> Result<(), NodeError> {
    if let Some(map) = v.as_mapping() {
        for (k, child) in map {
            let k = k.as_str().unwrap_or_default();
            let name = if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            };
            flatten(&name, child, out, path)?;
        }
        return Ok(());
    }
    let value = yaml_to_value(v).ok_or_else(|| {
        NodeError::Parameter(format!(
            "--params-file {path}: '{prefix}' is not a parameter value"
        ))
    })?;
    out.push((prefix.to_string(), value));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn specs() -> Vec<ParamSpec> {
        vec![
            ParamSpec::double("time_constant", 0.02, Kind::positive_up_to(0.0, 10.0), "s"),
            ParamSpec::string(
                "fidelity",
                "analytic",
                &["analytic", "coarse", "full"],
                "level",
            ),
            ParamSpec::integer("seed", 1, 0, 1000, "seed"),
        ]
    }

    #[test]
    fn only_an_optional_string_may_be_empty() {
        let specs = vec![
            ParamSpec::string("scene", "gripper_eps_free", &[], "scene"),
            ParamSpec::optional_string("packing_dir", "directory or none"),
        ];
        let p = Params::declare(specs, None, "/g/n", &[], &[]).unwrap();
        assert_eq!(p.values().string("packing_dir"), "");
        let e = p
            .set_all(&[("scene".into(), ParameterValue::String(String::new()))])
            .unwrap_err();
        assert!(
            e.contains("scene") && e.contains("a non-empty string"),
            "{e}"
        );
        p.set_all(&[("packing_dir".into(), ParameterValue::String("packs".into()))])
            .unwrap();
        p.set_all(&[("packing_dir".into(), ParameterValue::String(String::new()))])
            .unwrap();
        assert_eq!(p.values().string("packing_dir"), "");
        assert_eq!(p.values().string("scene"), "gripper_eps_free");
    }

    #[test]
    fn refused_sets_name_the_parameter_and_change_nothing() {
        let p = Params::declare(specs(), None, "/g/n", &[], &[]).unwrap();
        let before = p.values();
        let e = p
            .set_all(&[("time_constant".into(), ParameterValue::Double(-1.0))])
            .unwrap_err();
        assert!(e.contains("time_constant") && e.contains("(0, 10]"), "{e}");
        let e = p
            .set_all(&[("time_constant".into(), ParameterValue::String("x".into()))])
            .unwrap_err();
        assert!(e.contains("wrong type"), "{e}");
        let e = p
            .set_all(&[
                ("seed".into(), ParameterValue::Integer(5)),
                ("fidelity".into(), ParameterValue::String("best".into())),
            ])
            .unwrap_err();
        assert!(e.contains("fidelity") && e.contains("analytic"), "{e}");
        let e = p
            .set_all(&[("use_sim_time".into(), ParameterValue::Boolean(false))])
            .unwrap_err();
        assert!(e.contains("read-only"), "{e}");
        assert_eq!(p.values(), before);
        p.set_all(&[("seed".into(), ParameterValue::Integer(5))])
            .unwrap();
        assert_eq!(p.values().i64("seed"), 5);
    }

    #[test]
    fn files_and_overrides_apply_in_order_and_bad_values_are_refused() {
        let dir = std::env::temp_dir().join(format!("jamgrip-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.yaml");
        std::fs::write(
            &f,
            "/**:\n  ros__parameters:\n    seed: 2\nn:\n  ros__parameters:\n    time_constant: 1\n    \
             other:\n      nested: 3\nm:\n  ros__parameters:\n    seed: 9\n",
        )
        .unwrap();
        let files = vec![f.display().to_string()];
        let p = Params::declare(
            specs(),
            None,
            "/g/n",
            &files,
            &[("seed".into(), "4".into())],
        )
        .unwrap();
        let v = p.values();
        assert_eq!((v.i64("seed"), v.f64("time_constant")), (4, 1.0));
        let e = Params::declare(
            specs(),
            None,
            "/g/n",
            &files,
            &[("seed".into(), "-4".into())],
        )
        .err()
        .unwrap();
        assert!(
            e.to_string().contains("seed") && e.to_string().contains("[0, 1000]"),
            "{e}"
        );
        let (names, _) = p.list(&[], 0);
        assert_eq!(names.len(), 4);
    }
}
