//! The `--ros-args` command line of a ROS 2 node, as `ros2 run` and `ros2 launch` pass it:
//! `-r __ns:=/ns`, `-r __node:=name`, `-r from:=to` (topic and service remaps),
//! `-p name:=value` and `--params-file FILE`. Arguments before `--ros-args` (or after a closing
//! `--`) are the node's own and are returned untouched.

use crate::NodeError;

/// The parsed ROS arguments of one node.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __ns:=...`: the node's namespace (absolute).
    pub namespace: Option<String>,
    /// `-r __node:=...`: the node's name.
    pub node_name: Option<String>,
    /// `-r from:=to`, in order.
    pub remaps: Vec<(String, String)>,
    /// `-p name:=value`, in order (the value as written, parsed as YAML later).
    pub parameters: Vec<(String, String)>,
    /// `--params-file FILE`, in order.
    pub params_files: Vec<String>,
    /// Arguments outside `--ros-args ... [--]`.
    pub other: Vec<String>,
}

impl RosArgs {
    /// Parses `args` (without the program name).
    pub fn parse<I: IntoIterator<Item = String>>(args: I) -> Result<RosArgs, NodeError> {
        let mut out = RosArgs::default();
        let mut it = args.into_iter();
        let mut in_ros = false;
        while let Some(a) = it.next() {
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    out.other.push(a);
                }
                continue;
            }
            match a.as_str() {
                "--ros-args" => {}
                "--" => in_ros = false,
                "-r" | "--remap" => {
                    let rule = it.next().ok_or_else(|| missing(&a, "from:=to"))?;
                    let (from, to) = split_assignment(&a, &rule)?;
                    match from {
                        "__ns" => out.namespace = Some(normalize_namespace(to)?),
                        "__node" | "__name" => out.node_name = Some(to.to_string()),
                        _ => out.remaps.push((from.to_string(), to.to_string())),
                    }
                }
                "-p" | "--param" => {
                    let rule = it.next().ok_or_else(|| missing(&a, "name:=value"))?;
                    let (name, value) = split_assignment(&a, &rule)?;
                    out.parameters.push((name.to_string(), value.to_string()));
                }
                "--params-file" => {
                    let file = it.next().ok_or_else(|| missing(&a, "FILE"))?;
                    out.params_files.push(file);
                }
                "--log-level" | "--enclave" => {
                    // Accepted for compatibility with launch files; logging is /rosout + stderr.
                    it.next().ok_or_else(|| missing(&a, "VALUE"))?;
                }
                "--disable-rosout-logs"
                | "--disable-stdout-logs"
                | "--enable-rosout-logs"
                | "--enable-stdout-logs" => {}
                other => {
                    return Err(NodeError::Args(format!(
                        "unknown ROS argument '{other}' (valid: -r from:=to, -r __ns:=/ns, \
                         -r __node:=name, -p name:=value, --params-file FILE)"
                    )))
                }
            }
        }
        Ok(out)
    }
}

fn missing(flag: &str, what: &str) -> NodeError {
    NodeError::Args(format!("'{flag}' needs an argument {what}"))
}

fn split_assignment<'a>(flag: &str, rule: &'a str) -> Result<(&'a str, &'a str), NodeError> {
    match rule.split_once(":=") {
        Some((a, b)) if !a.is_empty() => Ok((a, b)),
        _ => Err(NodeError::Args(format!(
            "'{flag} {rule}': expected the form name:=value"
        ))),
    }
}

/// `ns` as an absolute namespace without a trailing slash (`/` for the root).
pub fn normalize_namespace(ns: &str) -> Result<String, NodeError> {
    let trimmed = ns.trim_end_matches('/');
    let abs = if trimmed.starts_with('/') {
        trimmed.to_string()
    } else {
        format!("/{trimmed}")
    };
    let ok = abs == "/"
        || abs[1..].split('/').all(|tok| {
            !tok.is_empty()
                && tok.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
                && tok.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !tok.contains("__")
        });
    if ok {
        Ok(abs)
    } else {
        Err(NodeError::Args(format!(
            "namespace '{ns}' is not a valid ROS 2 namespace (tokens of [A-Za-z0-9_], not \
             starting with a digit, no '__')"
        )))
    }
}

/// Resolves a topic or service name against namespace `ns` (absolute) and node `node`: absolute
/// names stay, `~/x` is private to the node, others are relative to the namespace.
pub fn resolve_name(ns: &str, node: &str, name: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else if let Some(private) = name.strip_prefix("~/") {
        join(&join(ns, node), private)
    } else if name == "~" {
        join(ns, node)
    } else {
        join(ns, name)
    }
}

fn join(ns: &str, rest: &str) -> String {
    if ns == "/" {
        format!("/{rest}")
    } else {
        format!("{ns}/{rest}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(str::to_string).collect()
    }

    #[test]
    fn parses_every_ros_argument_and_keeps_the_rest() {
        let a = RosArgs::parse(args(
            "--fast --ros-args -r __ns:=/left_gripper/ -r __node:=sim -r load_cell/wrench:=/x \
             -p seed:=3 -p scene:=gripper_glass_free --params-file a.yaml -- tail",
        ))
        .unwrap();
        assert_eq!(a.namespace.as_deref(), Some("/left_gripper"));
        assert_eq!(a.node_name.as_deref(), Some("sim"));
        assert_eq!(
            a.remaps,
            vec![("load_cell/wrench".to_string(), "/x".to_string())]
        );
        assert_eq!(a.parameters.len(), 2);
        assert_eq!(a.params_files, vec!["a.yaml".to_string()]);
        assert_eq!(a.other, vec!["--fast".to_string(), "tail".to_string()]);
    }

    #[test]
    fn refuses_malformed_arguments_with_the_expected_form() {
        let e = RosArgs::parse(args("--ros-args -p seed")).unwrap_err();
        assert!(e.to_string().contains("name:=value"), "{e}");
        let e = RosArgs::parse(args("--ros-args -r __ns:=/a__b")).unwrap_err();
        assert!(e.to_string().contains("namespace"), "{e}");
        let e = RosArgs::parse(args("--ros-args --bogus")).unwrap_err();
        assert!(e.to_string().contains("--bogus"), "{e}");
    }

    #[test]
    fn resolves_relative_private_and_absolute_names() {
        assert_eq!(
            resolve_name("/gripper", "sim", "load_cell/wrench"),
            "/gripper/load_cell/wrench"
        );
        assert_eq!(resolve_name("/gripper", "sim", "/clock"), "/clock");
        assert_eq!(resolve_name("/gripper", "sim", "~/x"), "/gripper/sim/x");
        assert_eq!(resolve_name("/", "sim", "a"), "/a");
    }
}
