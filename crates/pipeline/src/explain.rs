//! Every setting with its default, type, unit, allowed range or values and meaning, for
//! `legspring settings --explain` and `legspring.settings()`. Nothing here is written by hand:
//! the keys, types, choices and meanings come from the settings types' JSON schema (their doc
//! comments), the defaults from `Settings::default()`, and the ranges and units from the
//! validation itself, listened to while it checks ([`base::check::rules_applied`]).

use crate::run::{RawSettings, Settings};
use serde::Serialize;
use serde_json::Value;

/// One setting, as the explanation lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SettingDoc {
    /// `section.key` (the CLI's `--set` name; Python's `section__key`).
    pub key: String,
    /// The default (`null` when the setting is unset by default).
    pub default: Value,
    /// What kind of value it takes: `number`, `integer`, `boolean`, `text`, `list`, `choice`, or
    /// several joined by ` or `.
    pub kind: String,
    /// For a choice, the values allowed.
    pub choices: Vec<String>,
    /// The unit (and any condition) its range check names, when it has one.
    pub unit: Option<String>,
    /// Smallest value allowed, when checked.
    pub min: Option<f64>,
    /// Largest value allowed, when checked.
    pub max: Option<f64>,
    /// Whether it may be left unset.
    pub optional: bool,
    /// What it means (the setting's documentation).
    pub meaning: String,
}

/// A setting's explanation with the value it has in given settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Explained {
    /// The setting.
    #[serde(flatten)]
    pub doc: SettingDoc,
    /// Its value in those settings (`null` when unset).
    pub value: Value,
}

/// Every setting's explanation with its value in `settings`, in key order.
pub fn explain_values(settings: &Settings) -> Vec<Explained> {
    let values = serde_json::to_value(settings).unwrap_or(Value::Null);
    explain()
        .into_iter()
        .map(|doc| {
            let value = doc
                .key
                .split('.')
                .try_fold(&values, |v, k| v.get(k))
                .cloned()
                .unwrap_or(Value::Null);
            Explained { doc, value }
        })
        .collect()
}

/// Every setting, in key order.
pub fn explain() -> Vec<SettingDoc> {
    let schema = schemars::SchemaGenerator::default().into_root_schema_for::<RawSettings>();
    let root = schema.as_value();
    let defaults = serde_json::to_value(RawSettings::default()).unwrap_or(Value::Null);
    let mut docs = Vec::new();
    collect(root, root, "", &defaults, false, &mut docs);
    let rules = applied_rules(&docs);
    for d in &mut docs {
        if let Some(r) = rules.iter().find(|r| r.key == d.key) {
            d.min = Some(r.lo);
            d.max = Some(r.hi);
            d.unit = (!r.unit.is_empty()).then(|| r.unit.trim().to_string());
        }
    }
    docs.sort_by(|a, b| a.key.cmp(&b.key));
    docs
}

/// The range rules the validation applies: those of the defaults, and for each numeric
/// setting unset by default, the rule applied when it is set (to a value no range holds, so
/// that its check is the one that stops the validation).
fn applied_rules(docs: &[SettingDoc]) -> Vec<base::check::Rule> {
    let mut rules = base::check::rules_applied(|| {
        let _ = RawSettings::default().validate();
    });
    for d in docs
        .iter()
        .filter(|d| d.default.is_null() && d.kind == "number")
    {
        let probe = [(d.key.clone(), toml::Value::Float(f64::NAN))];
        let Ok(probe) = crate::run::unvalidated_settings(None, &probe) else {
            continue;
        };
        rules.extend(
            base::check::rules_applied(|| {
                let _ = probe.validate();
            })
            .into_iter()
            .filter(|r| r.key == d.key),
        );
    }
    rules
}

/// The schema `v` points to (through `$ref`), and whether it also allows null.
fn resolve<'a>(root: &'a Value, v: &'a Value) -> (&'a Value, bool) {
    if let Some(r) = v.get("$ref").and_then(Value::as_str) {
        let name = r.rsplit('/').next().unwrap_or("");
        let def = root.get("$defs").and_then(|d| d.get(name)).unwrap_or(v);
        return (resolve(root, def).0, false);
    }
    for key in ["anyOf", "oneOf"] {
        if let Some(alts) = v.get(key).and_then(Value::as_array) {
            let not_null: Vec<&Value> = alts.iter().filter(|a| !is_null(a)).collect();
            if not_null.len() == 1 && not_null.len() < alts.len() {
                return (resolve(root, not_null[0]).0, true);
            }
        }
    }
    let nullable = match v.get("type") {
        Some(Value::Array(t)) => t.iter().any(|x| x == "null"),
        _ => false,
    };
    (v, nullable)
}

fn is_null(v: &Value) -> bool {
    v.get("type").is_some_and(|t| t == "null")
}

/// Adds the settings under `schema` (a table) at `prefix`; under an `optional` table every key
/// is optional.
fn collect(
    root: &Value,
    schema: &Value,
    prefix: &str,
    defaults: &Value,
    optional_table: bool,
    out: &mut Vec<SettingDoc>,
) {
    let Some(props) = schema.get("properties").and_then(Value::as_object) else {
        return;
    };
    for (name, prop) in props {
        let key = if prefix.is_empty() {
            name.clone()
        } else {
            format!("{prefix}.{name}")
        };
        let (target, nullable) = resolve(root, prop);
        let optional = nullable || optional_table;
        let default = defaults.get(name).cloned().unwrap_or(Value::Null);
        if target.get("properties").is_some() {
            collect(root, target, &key, &default, optional, out);
            continue;
        }
        let (kind, choices) = kind_of(root, target);
        out.push(SettingDoc {
            key,
            default,
            kind,
            choices,
            unit: None,
            min: None,
            max: None,
            optional,
            meaning: meaning(prop, target),
        });
    }
}

/// The kind of value a leaf schema takes, and its choices.
fn kind_of(root: &Value, v: &Value) -> (String, Vec<String>) {
    let consts: Vec<String> = match (v.get("oneOf"), v.get("enum")) {
        (Some(Value::Array(alts)), _) => alts
            .iter()
            .filter_map(|a| {
                a.get("const")
                    .or_else(|| a.get("enum").and_then(|e| e.get(0)))
            })
            .filter_map(|c| c.as_str().map(str::to_string))
            .collect(),
        (_, Some(Value::Array(e))) => e
            .iter()
            .filter_map(|c| c.as_str().map(str::to_string))
            .collect(),
        _ => Vec::new(),
    };
    if !consts.is_empty() {
        return ("choice".into(), consts);
    }
    if let Some(items) = v.get("items") {
        let (item, choices) = kind_of(root, resolve(root, items).0);
        return (format!("list of {item}"), choices);
    }
    if let Some(alts) = v.get("anyOf").and_then(Value::as_array) {
        let kinds: Vec<String> = alts
            .iter()
            .map(|a| kind_of(root, resolve(root, a).0).0)
            .collect();
        return (kinds.join(" or "), Vec::new());
    }
    let types: Vec<&str> = match v.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(t)) => t
            .iter()
            .filter_map(Value::as_str)
            .filter(|t| *t != "null")
            .collect(),
        _ => Vec::new(),
    };
    let kind = types
        .iter()
        .map(|t| match *t {
            "string" => "text",
            "array" => "list",
            "object" => "table",
            other => other,
        })
        .collect::<Vec<_>>()
        .join(" or ");
    (
        if kind.is_empty() {
            "value".into()
        } else {
            kind
        },
        Vec::new(),
    )
}

/// The setting's documentation: the field's doc comment, else its type's; one paragraph,
/// rustdoc's link brackets removed.
fn meaning(prop: &Value, target: &Value) -> String {
    let text = prop
        .get("description")
        .or_else(|| target.get("description"))
        .and_then(Value::as_str)
        .unwrap_or("");
    let first = text.split("\n\n").next().unwrap_or("");
    first
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace("[`", "`")
        .replace("`]", "`")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_setting_is_explained_with_its_default_and_the_enforced_range() {
        let docs = explain();
        let get = |k: &str| {
            docs.iter()
                .find(|d| d.key == k)
                .unwrap_or_else(|| panic!("{k} missing"))
        };
        // Every key of the default settings' TOML is listed, and the optional ones beside.
        let toml = toml::Value::try_from(RawSettings::default()).unwrap();
        fn leaves(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
            match v.as_table() {
                Some(t) if !t.is_empty() || prefix.is_empty() => {
                    for (k, x) in t {
                        let key = if prefix.is_empty() {
                            k.clone()
                        } else {
                            format!("{prefix}.{k}")
                        };
                        leaves(x, &key, out);
                    }
                }
                _ => out.push(prefix.to_string()),
            }
        }
        let mut keys = Vec::new();
        leaves(&toml, "", &mut keys);
        for k in &keys {
            assert!(docs.iter().any(|d| &d.key == k), "{k} is not explained");
        }
        for d in &docs {
            assert!(!d.meaning.is_empty(), "{} has no meaning", d.key);
        }
        let cutoff = get("estimate.cutoff_hz");
        assert_eq!(cutoff.default, serde_json::json!(25.0));
        assert_eq!((cutoff.min, cutoff.max), (Some(0.5), Some(200.0)));
        assert!(
            cutoff.unit.as_deref().unwrap().starts_with("Hz"),
            "{cutoff:?}"
        );
        // An optional setting gets the range its check applies once it is set.
        let mass = get("ingest.body_mass_kg");
        assert!(mass.optional && mass.default.is_null(), "{mass:?}");
        assert!(mass.min.is_some() && mass.max.is_some(), "{mass:?}");
        let method = get("estimate.method");
        assert_eq!(method.kind, "choice");
        assert!(method.choices.iter().any(|c| c == "pairwise"), "{method:?}");
        // The range shown is the one enforced: a value just outside it is refused.
        for d in docs
            .iter()
            .filter(|d| d.kind == "number" && d.max.is_some())
        {
            let hi = d.max.unwrap();
            let over = hi + hi.abs().max(1.0);
            let r =
                crate::run::build_settings_with(None, &[(d.key.clone(), toml::Value::Float(over))]);
            assert!(
                r.is_err(),
                "{} = {over} was accepted beyond its max {hi}",
                d.key
            );
        }
    }
}
