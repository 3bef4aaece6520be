//! ROS 2 names: remap rules as rcl parses them (`rcl/src/rcl/arguments.c`), and the
//! expansion and remapping of a node's topic and service names (`rcl_expand_topic_name`,
//! `rcl/src/rcl/remap.c`). Pure functions.
//!
//! ```
//! use helicoid_node::ros_names::{expand_name, remap_name, NameKind, RemapRule};
//! let rules = [RemapRule::parse("foot_forces:=/hex1/forces").unwrap()];
//! let name = expand_name("foot_forces", "legs", "/hex1");
//! assert_eq!(name, "/hex1/foot_forces");
//! assert_eq!(remap_name(&name, NameKind::Topic, &rules, "legs", "/hex1"), "/hex1/forces");
//! ```

use std::fmt;

/// A remap rule rcl would not parse. Display: `couldn't parse remap rule '<rule>': <reason>`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("couldn't parse remap rule '{rule}': {reason}")]
pub struct RemapError {
    /// The rule as given.
    pub rule: String,
    /// Why.
    pub reason: String,
}

/// What a remap rule replaces.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Remap {
    /// `__node:=NAME` (or `__name:=NAME`): the node's name.
    NodeName(String),
    /// `__ns:=/NS`: the node's namespace.
    Namespace(String),
    /// `from:=to`, for topics and services (a `rostopic://` or `rosservice://` prefix
    /// limits it to one kind).
    Name {
        /// Applies to topic names.
        topic: bool,
        /// Applies to service names.
        service: bool,
        /// The name matched, as written (expanded against the node when matching).
        from: String,
        /// The replacement, as written (expanded the same way).
        to: String,
    },
}

/// One `-r` rule: an optional node-name prefix (`legs:foot_forces:=x` applies only to a
/// node named `legs`) and what it remaps.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RemapRule {
    /// The node-name prefix, if any.
    pub node: Option<String>,
    /// The replacement.
    pub remap: Remap,
}

/// A name token as rcl's lexer reads it: letters, digits and `_`.
pub(crate) fn token_len(s: &str) -> usize {
    s.bytes()
        .take_while(|b| b.is_ascii_alphanumeric() || *b == b'_')
        .count()
}

/// Splits an optional `node:` prefix (a token and a colon that does not start `:=`).
pub(crate) fn node_prefix(s: &str) -> (Option<&str>, &str) {
    let n = token_len(s);
    // `rostopic://` and `rosservice://` are a scheme, not a node name.
    if n > 0 && s[n..].starts_with(':') && !s[n..].starts_with(":=") && !s[n..].starts_with("://") {
        (Some(&s[..n]), &s[n + 1..])
    } else {
        (None, s)
    }
}

/// Checks a name of tokens separated by `/`, optionally starting with `/` or `~/`, as the
/// two sides of a remap rule are (rcl: `token ( '/' token )*`).
fn check_rule_name(name: &str, side: &str) -> Result<(), String> {
    let body = name
        .strip_prefix("~/")
        .or_else(|| name.strip_prefix('/'))
        .unwrap_or(name);
    if name == "~" {
        return Ok(());
    }
    for tok in body.split('/') {
        if tok.contains('*') {
            return Err(format!("wildcard '{tok}' is not implemented (rcl refuses it too)"));
        }
        if tok.starts_with('\\') {
            return Err("backreferences are not implemented (rcl refuses them too)".into());
        }
        if tok.is_empty() || token_len(tok) != tok.len() {
            return Err(format!("the {side} {name:?} is not a name of tokens separated by '/'"));
        }
    }
    Ok(())
}

impl RemapRule {
    /// Parses `[node:](__node:=NAME | __name:=NAME | __ns:=/NS | [rostopic://|rosservice://]from:=to)`.
    pub fn parse(rule: &str) -> Result<RemapRule, RemapError> {
        let err = |reason: String| RemapError {
            rule: rule.into(),
            reason,
        };
        let (node, rest) = node_prefix(rule);
        let (lhs, rhs) = rest.split_once(":=").ok_or_else(|| err("no ':=' separator".into()))?;
        let remap = match lhs {
            "__node" | "__name" => {
                if rhs.is_empty() || token_len(rhs) != rhs.len() || rhs.starts_with(|c: char| c.is_ascii_digit()) {
                    return Err(err(format!("node name not remapped to invalid name: {rhs:?}")));
                }
                Remap::NodeName(rhs.into())
            }
            "__ns" => {
                let trimmed = if rhs.len() > 1 { rhs.trim_end_matches('/') } else { rhs };
                if !trimmed.starts_with('/') {
                    return Err(err(format!(
                        "namespace not remapped to a fully qualified name (found: {rhs})"
                    )));
                }
                if trimmed != "/" {
                    check_rule_name(trimmed, "namespace").map_err(err)?;
                }
                Remap::Namespace(trimmed.into())
            }
            _ => {
                let (topic, service, from) = if let Some(f) = lhs.strip_prefix("rostopic://") {
                    (true, false, f)
                } else if let Some(f) = lhs.strip_prefix("rosservice://") {
                    (false, true, f)
                } else {
                    (true, true, lhs)
                };
                if from.starts_with("__") {
                    return Err(err(format!("{from:?} is not a remappable name")));
                }
                check_rule_name(from, "match").map_err(err)?;
                check_rule_name(rhs, "replacement").map_err(err)?;
                Remap::Name {
                    topic,
                    service,
                    from: from.into(),
                    to: rhs.into(),
                }
            }
        };
        Ok(RemapRule {
            node: node.map(str::to_owned),
            remap,
        })
    }

    pub(crate) fn applies_to(&self, node_name: &str) -> bool {
        self.node.as_deref().is_none_or(|n| n == node_name)
    }
}

impl fmt::Display for RemapRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(n) = &self.node {
            write!(f, "{n}:")?;
        }
        match &self.remap {
            Remap::NodeName(n) => write!(f, "__node:={n}"),
            Remap::Namespace(n) => write!(f, "__ns:={n}"),
            Remap::Name {
                topic,
                service,
                from,
                to,
            } => {
                let scheme = match (topic, service) {
                    (true, false) => "rostopic://",
                    (false, true) => "rosservice://",
                    _ => "",
                };
                write!(f, "{scheme}{from}:={to}")
            }
        }
    }
}

/// Whether a name is a topic's or a service's (remap rules may apply to one kind only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NameKind {
    /// A topic.
    Topic,
    /// A service.
    Service,
}

/// Expands a topic or service name against a node, as `rcl_expand_topic_name` does:
/// absolute stays, `~` and `~/x` are the node's private names (`/ns/node/x`), anything else
/// is relative to the namespace; `{node}`, `{ns}` and `{namespace}` are substituted.
pub fn expand_name(name: &str, node: &str, namespace: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    let name = name
        .replace("{node}", node)
        .replace("{namespace}", ns)
        .replace("{ns}", ns);
    if name.starts_with('/') {
        name
    } else if name == "~" {
        format!("{ns}/{node}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else {
        format!("{ns}/{name}")
    }
}

/// The name `expanded` (already expanded) becomes under `rules`: the replacement of the
/// first rule of its kind (and for this node) whose expanded match equals it, expanded; or
/// `expanded` itself. As `rcl_remap_topic_name` / `rcl_remap_service_name`.
pub fn remap_name(expanded: &str, kind: NameKind, rules: &[RemapRule], node: &str, namespace: &str) -> String {
    for r in rules.iter().filter(|r| r.applies_to(node)) {
        if let Remap::Name {
            topic,
            service,
            from,
            to,
        } = &r.remap
        {
            let right_kind = match kind {
                NameKind::Topic => *topic,
                NameKind::Service => *service,
            };
            if right_kind && expand_name(from, node, namespace) == expanded {
                return expand_name(to, node, namespace);
            }
        }
    }
    expanded.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remap_rules_parse_as_rcl_parses_them() {
        let r = |s: &str| RemapRule::parse(s).map(|r| r.to_string());
        assert_eq!(r("__node:=legs").unwrap(), "__node:=legs");
        assert_eq!(r("__name:=legs").unwrap(), "__node:=legs");
        assert_eq!(r("__ns:=/hex1/").unwrap(), "__ns:=/hex1");
        assert_eq!(r("legs:foot_forces:=/x").unwrap(), "legs:foot_forces:=/x");
        assert_eq!(
            r("rosservice://~/get_parameters:=p").unwrap(),
            "rosservice://~/get_parameters:=p"
        );
        let e = |s: &str| RemapRule::parse(s).unwrap_err().to_string();
        assert!(
            e("__ns:=hex1").contains("not remapped to a fully qualified name"),
            "{}",
            e("__ns:=hex1")
        );
        assert!(e("__node:=/x").contains("invalid name"));
        assert!(e("foo/*:=bar").contains("wildcard"));
        assert!(e("foo:=\\1").contains("backreferences"));
        assert!(e("foo").contains("no ':='"));
        assert!(e("fo-o:=bar").contains("not a name"));
    }

    #[test]
    fn names_expand_and_remap_against_the_node() {
        assert_eq!(expand_name("foot_forces", "legs", "/hex1"), "/hex1/foot_forces");
        assert_eq!(expand_name("~/markers", "legs", "/hex1"), "/hex1/legs/markers");
        assert_eq!(expand_name("/diagnostics", "legs", "/hex1"), "/diagnostics");
        assert_eq!(expand_name("foot_forces", "helicoid", "/"), "/foot_forces");
        assert_eq!(expand_name("{node}/x", "legs", "/a"), "/a/legs/x");
        let rules: Vec<RemapRule> = [
            "other:foot_forces:=nope",
            "rosservice://foot_forces:=nope",
            "/hex1/foot_forces:=forces",
        ]
        .iter()
        .map(|s| RemapRule::parse(s).unwrap())
        .collect();
        let t = |n: &str| {
            remap_name(
                &expand_name(n, "legs", "/hex1"),
                NameKind::Topic,
                &rules,
                "legs",
                "/hex1",
            )
        };
        assert_eq!(t("foot_forces"), "/hex1/forces");
        assert_eq!(t("/foot_forces"), "/foot_forces");
        assert_eq!(
            remap_name("/hex1/foot_forces", NameKind::Service, &rules, "legs", "/hex1"),
            "/hex1/nope"
        );
    }
}
