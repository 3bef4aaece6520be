//! The field table of docs/configuration.md is the configuration table
//! (`helicoid_config::schema::FIELDS`) with each field's default: this test fails when they
//! differ. `HELICOID_WRITE_DOCS=1 cargo test --release -p helicoid-node --test config_doc`
//! rewrites the table in the file.

use helicoid_config::schema::{self, Field};
use helicoid_node::config::NodeConfig;
use serde_norway::Value;

const BEGIN: &str = "<!-- fields: generated from helicoid_config::schema::FIELDS (tests/config_doc.rs) -->\n";
const END: &str = "<!-- end of fields -->";

/// The table's default cell of `f`: the `Default` of its section, as YAML.
fn default_cell(defaults: &Value, f: &Field) -> String {
    if f.name.starts_with("legs.*.") {
        return format!("unset: `legs.defaults.{}`", &f.name["legs.*.".len()..]);
    }
    if f.name == "legs.list" {
        return "required".into();
    }
    match schema::value_at(defaults, f.name) {
        None | Some(Value::Null) => "unset".into(),
        Some(Value::String(s)) => format!("`{s}`"),
        Some(v) => format!("`{}`", serde_norway::to_string(v).unwrap_or_default().trim_end()),
    }
}

fn table() -> String {
    // Every section's `Default` (the legs have none: one leg, its overrides unset).
    let cfg: NodeConfig = serde_norway::from_str("legs: {list: [{name: lf}]}").unwrap();
    let defaults = cfg.tree();
    schema::markdown(|f| default_cell(&defaults, f))
}

#[test]
fn the_docs_field_table_is_the_configuration_table() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/configuration.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let start = doc.find(BEGIN).expect("the table's begin marker") + BEGIN.len();
    let end = start + doc[start..].find(END).expect("the table's end marker");
    let want = table();
    if std::env::var_os("HELICOID_WRITE_DOCS").is_some() {
        std::fs::write(&path, format!("{}{want}{}", &doc[..start], &doc[end..])).unwrap();
        return;
    }
    assert!(
        doc[start..end] == want,
        "docs/configuration.md's field table differs from helicoid_config::schema::FIELDS; \
         rewrite it with HELICOID_WRITE_DOCS=1 cargo test --release -p helicoid-node --test config_doc. \
         The table:\n{want}"
    );
    // Every field is one row.
    assert_eq!(want.lines().count(), schema::FIELDS.len() + 2);
}
