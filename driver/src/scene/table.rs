//! Scene files as TOML tables: reading (empty and binary files rejected), `--set`
//! overrides (dotted keys, `name[index]` into arrays of tables), deserializing into
//! [`Scene`] with errors that name the dotted key, and [`load`]: all of it, then
//! validation and resolution.

use std::path::{Path, PathBuf};

use super::{Resolved, Scene};
use crate::error::{CliError, CliResult};
use crate::limits::MAX_KEY_DEPTH;
use crate::program::Program;

/// Read a scene file into a TOML table (empty and binary files rejected).
pub fn read_table(path: &Path) -> CliResult<toml::Table> {
    let bytes = crate::input::read_bounded(path, "scene file", crate::input::MAX_SCENE_BYTES)?;
    if bytes.contains(&0) {
        return Err(CliError::input(format!(
            "scene file {}: binary file (contains NUL bytes); expected a TOML text file",
            path.display()
        )));
    }
    let text = String::from_utf8(bytes).map_err(|_| {
        CliError::input(format!("scene file {}: not UTF-8 text; expected a TOML text file", path.display()))
    })?;
    if text.trim().is_empty() {
        return Err(CliError::input(format!(
            "scene file {}: empty; a scene needs at least [model], [domain] and [time]",
            path.display()
        )));
    }
    let table = text.parse::<toml::Table>().map_err(|e| {
        let msg = e.to_string().split_whitespace().collect::<Vec<_>>().join(" ");
        CliError::input(format!("scene file {}: invalid TOML: {msg}", path.display()))
    })?;
    if table.is_empty() {
        return Err(CliError::input(format!(
            "scene file {}: empty (no keys); a scene needs at least [model], [domain] and [time]",
            path.display()
        )));
    }
    Ok(table)
}

/// Apply one `--set key.path=value` override (TOML value syntax; a bare word is a string).
pub fn apply_override(table: &mut toml::Table, spec: &str) -> CliResult<()> {
    let (key, raw) = spec.split_once('=').ok_or_else(|| {
        CliError::input(format!("--set {spec:?}: expected key=value, e.g. --set time.dt=0.01"))
    })?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || key.split('.').any(|k| k.is_empty()) {
        return Err(CliError::input(format!(
            "--set {spec:?}: empty key; expected a dotted path like time.dt"
        )));
    }
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    set_key(table, key, value, "--set")
}

/// Set dotted `key` of `table` to `value`, creating tables on the way; a part `name[i]`
/// indexes an existing array of tables (`initial.density[1].amplitude`). `what` names the
/// source in errors (`--set`, `sweep.vary`).
pub fn set_key(table: &mut toml::Table, key: &str, value: toml::Value, what: &str) -> CliResult<()> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() > MAX_KEY_DEPTH {
        return Err(CliError::input(format!(
            "{what}: key has {} dotted parts; scene keys have at most {MAX_KEY_DEPTH}",
            parts.len()
        )));
    }
    let mut cur = table;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let here = parts[..=i].join(".");
        let (name, index) = split_index(part)
            .ok_or_else(|| CliError::input(format!("{what} {key}: {here}: expected name or name[index]")))?;
        let entry = match index {
            None if last => {
                cur.insert(name.to_string(), value);
                return Ok(());
            }
            None => cur.entry(name.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())),
            Some(k) => {
                let arr = match cur.get_mut(name) {
                    Some(toml::Value::Array(a)) => a,
                    _ => {
                        return Err(CliError::input(format!(
                            "{what} {key}: {name} is not an array in the scene"
                        )))
                    }
                };
                let n = arr.len();
                let slot = arr.get_mut(k).ok_or_else(|| {
                    CliError::input(format!(
                        "{what} {key}: {name} has {n} entries, so index {k} does not exist"
                    ))
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
        };
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(CliError::input(format!("{what} {key}: {here} is not a table"))),
        };
    }
    Ok(())
}

/// `name` or `name[index]`.
fn split_index(part: &str) -> Option<(&str, Option<usize>)> {
    match part.split_once('[') {
        None => Some((part, None)),
        Some((name, rest)) => {
            let k = rest.strip_suffix(']')?.trim().parse().ok()?;
            (!name.is_empty()).then_some((name, Some(k)))
        }
    }
}

/// Deserialize a table into a scene; errors name the dotted key and suggest the nearest
/// valid key for a misspelt one. The sections of `program`'s commands are set aside into
/// [`Scene::sections`] (their command checks them).
pub fn from_table(mut table: toml::Table, origin: &str, program: Program) -> CliResult<Scene> {
    if let Some(toml::Value::Table(d)) = table.get("discretization") {
        if d.contains_key("fe") {
            return Err(CliError::input(format!(
                "{origin}: discretization.fe is no longer a key: it chose nothing (the finite elements of the grid Lagrangian are the model's, see vpm list); remove the line"
            )));
        }
    }
    let mut sections = std::collections::BTreeMap::new();
    for c in program.commands {
        match table.remove(c.section()) {
            None => {}
            Some(toml::Value::Table(t)) => {
                sections.insert(c.section().to_string(), t);
            }
            Some(v) => {
                return Err(CliError::input(format!(
                    "{origin}: key \"{}\" = {v}: must be a table ([{}], read by vpm {})",
                    c.section(),
                    c.section(),
                    c.name()
                )))
            }
        }
    }
    if sections.len() > 1 {
        let names: Vec<String> = sections.keys().map(|s| format!("[{s}]")).collect();
        return Err(CliError::input(format!(
            "{origin}: {} are sections of different commands; a scene has at most one",
            names.join(" and ")
        )));
    }
    let mut scene: Scene = deserialize_at(toml::Value::Table(table), "")
        .map_err(|e| CliError::input(format!("{origin}: {}", e.msg)))?;
    scene.sections = sections;
    Ok(scene)
}

/// Deserialize `value`, the table at dotted key `prefix` ("" for the whole scene); errors
/// name the full dotted key and suggest the nearest valid key for a misspelt one.
pub fn deserialize_at<T: serde::de::DeserializeOwned>(value: toml::Value, prefix: &str) -> CliResult<T> {
    serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
        let path = e.path().to_string();
        let path = match (prefix, path.as_str()) {
            ("", _) => path,
            (p, "." | "") => p.to_string(),
            (p, rest) => format!("{p}.{rest}"),
        };
        let inner = e.into_inner().to_string();
        // toml appends "in `key`" / "for key `key`" on a new line; the path says it already.
        let inner = inner.lines().next().unwrap_or("").trim().to_string();
        let inner = match inner.find(" for key `") {
            Some(i) => inner[..i].to_string(),
            None => inner,
        };
        CliError::input(describe_serde_error(&path, &inner))
    })
}

fn describe_serde_error(path: &str, inner: &str) -> String {
    // "unknown field `dtt`, expected one of `scheme`, `dt`, ..."
    if let Some(rest) = inner.strip_prefix("unknown field `") {
        let (field, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        let parent = path.rsplit_once('.').map(|(p, _)| p).unwrap_or("");
        let full = if path == "." || path.is_empty() {
            field.to_string()
        } else if path.ends_with(field) {
            path.to_string()
        } else if parent.is_empty() {
            format!("{path}.{field}")
        } else {
            path.to_string()
        };
        let prefix = match full.rsplit_once('.') {
            Some((p, _)) => format!("{p}."),
            None => String::new(),
        };
        let hint = match crate::error::nearest(field, expected.iter().copied()) {
            Some(c) => format!("; did you mean \"{prefix}{c}\"?"),
            None => String::new(),
        };
        return format!("unknown key \"{full}\"{hint} (valid keys here: {})", expected.join(", "));
    }
    if let Some(rest) = inner.strip_prefix("missing field `") {
        let field = rest.split('`').next().unwrap_or(rest);
        let full = if path == "." || path.is_empty() { field.to_string() } else { format!("{path}.{field}") };
        return format!("missing required key \"{full}\"");
    }
    if inner.starts_with("invalid type: map, expected a sequence") {
        return format!(
            "key \"{path}\" must be an array of tables (written [[{path}]]), not one table ([{path}])"
        );
    }
    if let Some(plain) = plain_type_error(inner) {
        return format!("key \"{path}\" {plain}");
    }
    format!("key \"{path}\": {inner}")
}

/// serde's "invalid type: string \"abc\", expected f64" in the scene's words: "must be a
/// number, not the string \"abc\"". `None` for any other message.
fn plain_type_error(inner: &str) -> Option<String> {
    let rest = inner.strip_prefix("invalid type: ").or_else(|| inner.strip_prefix("invalid value: "))?;
    let (got, expected) = rest.rsplit_once(", expected ")?;
    let want = match expected.trim() {
        "f64" | "f32" => "a number",
        "i64" | "i32" | "i16" | "i8" | "isize" => "a whole number",
        "u64" | "u32" | "u16" | "u8" | "usize" => "a whole number >= 0",
        "a boolean" => "true or false",
        "a string" | "a borrowed string" | "a character" => "a string in quotes",
        "a sequence" => "an array, e.g. [1, 2]",
        e if e == "a map" || e.starts_with("struct ") || e.starts_with("a table") => "a table",
        other => other,
    };
    let got = got.trim();
    let literal = |what: &str| got.strip_prefix(what).map(|v| v.trim().trim_matches('`').to_string());
    let got = if let Some(v) = literal("floating point") {
        v
    } else if let Some(v) = literal("integer") {
        v
    } else if let Some(v) = literal("boolean") {
        v
    } else if let Some(v) = got.strip_prefix("string ") {
        format!("the string {v}")
    } else {
        match got {
            "sequence" => "an array".to_string(),
            "map" => "a table".to_string(),
            other => other.to_string(),
        }
    };
    Some(format!("must be {want}, not {got}"))
}

/// Load, override, deserialize, validate and resolve a scene file.
pub fn load(path: &Path, overrides: &[String], program: Program) -> CliResult<Resolved> {
    let mut table = read_table(path)?;
    for o in overrides {
        apply_override(&mut table, o)?;
    }
    let origin = format!("scene file {}", path.display());
    let blame = |e| blame_overrides(e, &origin, overrides);
    let scene = from_table(table, &origin, program).map_err(blame)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let base = if base.as_os_str().is_empty() { PathBuf::from(".") } else { base };
    let base = std::fs::canonicalize(&base).unwrap_or(base);
    let mut res =
        scene.resolve(&base, program).map_err(|e| blame(CliError::input(format!("{origin}: {}", e.msg))))?;
    res.origin = origin;
    Ok(res)
}

/// An error `"{origin}: …"` about a key that a `--set` gave is the `--set`'s, not the scene
/// file's: it reads `"--set time.dtt=0.1 (scene file a.toml): unknown key …"`. The last
/// override naming a key the message names wins; other errors are returned unchanged.
pub fn blame_overrides(e: CliError, origin: &str, overrides: &[String]) -> CliError {
    let Some(rest) = e.msg.strip_prefix(origin).and_then(|r| r.strip_prefix(": ")) else { return e };
    let names = |key: &str| {
        let ident = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
        rest.match_indices(key).any(|(i, _)| {
            let before = rest[..i].chars().next_back();
            let after = rest[i + key.len()..].chars().next();
            !before.is_some_and(ident) && !after.is_some_and(|c| ident(c) && c != '.')
        })
    };
    let culprit = overrides.iter().rev().find(|spec| {
        let key = spec.split_once('=').map_or(spec.as_str(), |(k, _)| k).trim();
        !key.is_empty() && names(key)
    });
    match culprit {
        Some(spec) => CliError { code: e.code, msg: format!("--set {spec} ({origin}): {rest}") },
        None => e,
    }
}
