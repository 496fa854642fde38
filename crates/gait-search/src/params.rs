//! Numeric configuration fields addressed by path (`walker.ankle.k_a`, or `ankle.k_a` for
//! short), and ties between them (`ankle.k_b = 1.8 * ankle.k_a`): what continuation, sweeps and
//! atlases vary.
//!
//! A path names a field of [`WalkerConfig`]'s TOML layout; a path that does not start with one
//! of its tables (`walker`, `hip_torque`, `sim`, `start`) is looked up under `walker`. Setting a
//! field goes through serde, so the result is validated like any configuration file.

use contact_phases::WalkerConfig;
use serde_json::Value;

/// Why a path or a tie cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No numeric field at this path.
    #[error("no numeric configuration field `{path}`")]
    NoSuchField {
        /// The path given.
        path: String,
    },
    /// A tie could not be parsed.
    #[error("cannot read tie `{text}`: expected `target = [factor *] source [+ offset]`")]
    BadTie {
        /// The text given.
        text: String,
    },
    /// The configuration with the new value is invalid.
    #[error("`{path}` = {value}: {reason}")]
    Invalid {
        /// The field.
        path: String,
        /// The value set.
        value: f64,
        /// What validation said.
        reason: String,
    },
}

const TABLES: [&str; 4] = ["walker", "hip_torque", "sim", "start"];

fn full_path(path: &str) -> String {
    let first = path.split('.').next().unwrap_or("");
    if TABLES.contains(&first) || path == "description" {
        path.to_string()
    } else {
        format!("walker.{path}")
    }
}

/// The full path of a field (`ankle.k_a` -> `walker.ankle.k_a`): two paths name the same
/// field when their full paths are equal.
pub fn canonical(path: &str) -> String {
    full_path(path.trim())
}

fn lookup<'a>(v: &'a mut Value, path: &str) -> Option<&'a mut Value> {
    let mut cur = v;
    for key in path.split('.') {
        cur = match cur {
            Value::Object(map) => map.get_mut(key)?,
            Value::Array(a) => a.get_mut(key.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// The value of the numeric field at `path`.
pub fn get(config: &WalkerConfig, path: &str) -> Result<f64, ParamError> {
    let full = full_path(path);
    let mut v = serde_json::to_value(config).map_err(|_| ParamError::NoSuchField {
        path: path.to_string(),
    })?;
    lookup(&mut v, &full)
        .and_then(|x| x.as_f64())
        .ok_or_else(|| ParamError::NoSuchField {
            path: path.to_string(),
        })
}

/// Set the numeric field at `path` (validated).
pub fn set(config: &mut WalkerConfig, path: &str, value: f64) -> Result<(), ParamError> {
    set_many(config, &[(path.to_string(), value)])
}

/// Set several fields at once, then validate. A configuration that validation refuses is
/// blamed on the field that fails: the one the validation error names if it is among
/// `values`, else the first of `values` whose setting (after those before it) gives an
/// invalid configuration.
pub fn set_many(config: &mut WalkerConfig, values: &[(String, f64)]) -> Result<(), ParamError> {
    let original = serde_json::to_value(&*config).map_err(|_| ParamError::NoSuchField {
        path: String::new(),
    })?;
    let mut v = original.clone();
    put(&mut v, values)?;
    let reason = match build(v) {
        Ok(new) => {
            *config = new;
            return Ok(());
        }
        Err(reason) => reason,
    };
    let blame = |k: usize, reason: String| {
        let (path, value) = values.get(k).cloned().unwrap_or_default();
        Err(ParamError::Invalid {
            path,
            value,
            reason,
        })
    };
    if let Some(field) = &reason.1 {
        if let Some(k) = values.iter().position(|(p, _)| full_path(p) == *field) {
            return blame(k, reason.0);
        }
    }
    for k in 0..values.len() {
        let mut v = original.clone();
        put(&mut v, &values[..=k])?;
        if let Err((why, _)) = build(v) {
            return blame(k, why);
        }
    }
    blame(0, reason.0)
}

/// Write `values` into the JSON form of a configuration.
fn put(v: &mut Value, values: &[(String, f64)]) -> Result<(), ParamError> {
    for (path, value) in values {
        let slot = lookup(v, &full_path(path))
            .filter(|x| x.is_number())
            .ok_or_else(|| ParamError::NoSuchField { path: path.clone() })?;
        *slot = serde_json::Number::from_f64(*value)
            .map(Value::Number)
            .ok_or_else(|| ParamError::Invalid {
                path: path.clone(),
                value: *value,
                reason: "not a finite number".into(),
            })?;
    }
    Ok(())
}

/// The validated configuration of a JSON form, or why not (and the field validation named).
fn build(v: Value) -> Result<WalkerConfig, (String, Option<String>)> {
    let new: WalkerConfig = serde_json::from_value(v).map_err(|e| (e.to_string(), None))?;
    new.validate().map_err(|e| {
        let field = match &e {
            contact_phases::PhaseError::Invalid { field, .. } => Some(field.to_string()),
            _ => None,
        };
        (e.to_string(), field)
    })?;
    Ok(new)
}

/// A tie `target = factor * source + offset` between two fields.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Tie {
    /// The field that follows.
    pub target: String,
    /// The field it follows.
    pub source: String,
    /// Multiplier.
    pub factor: f64,
    /// Offset.
    pub offset: f64,
}

impl Tie {
    /// Parse `target = [factor *] source [+|- offset]`, e.g. `ankle.k_b = 1.8 * ankle.k_a`.
    pub fn parse(text: &str) -> Result<Tie, ParamError> {
        let bad = || ParamError::BadTie {
            text: text.to_string(),
        };
        let (target, rhs) = text.split_once('=').ok_or_else(bad)?;
        let target = target.trim().to_string();
        let rhs = rhs.replace(' ', "");
        let (prod, offset) = match rhs.rfind(['+', '-']).filter(|&i| i > 0) {
            Some(i) if !rhs[..i].ends_with(['e', 'E', '*']) => {
                let off: f64 = rhs[i..]
                    .trim_start_matches('+')
                    .parse()
                    .map_err(|_| bad())?;
                (rhs[..i].to_string(), off)
            }
            _ => (rhs.clone(), 0.0),
        };
        let (factor, source) = match prod.split_once('*') {
            Some((a, b)) => match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(f), Err(_)) => (f, b.to_string()),
                (Err(_), Ok(f)) => (f, a.to_string()),
                _ => return Err(bad()),
            },
            None => (1.0, prod.clone()),
        };
        if target.is_empty() || source.is_empty() || source.parse::<f64>().is_ok() {
            return Err(bad());
        }
        Ok(Tie {
            target,
            source,
            factor,
            offset,
        })
    }
}

/// Set `path = value` and apply the ties (in order), validated once at the end.
pub fn set_with_ties(
    config: &mut WalkerConfig,
    values: &[(String, f64)],
    ties: &[Tie],
) -> Result<(), ParamError> {
    let mut all: Vec<(String, f64)> = values.to_vec();
    for tie in ties {
        let src = match all
            .iter()
            .find(|(p, _)| full_path(p) == full_path(&tie.source))
        {
            Some((_, v)) => *v,
            None => get(config, &tie.source)?,
        };
        all.push((tie.target.clone(), tie.factor * src + tie.offset));
    }
    set_many(config, &all)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_ties() {
        let mut c = WalkerConfig::preset("gait2").unwrap();
        assert_eq!(get(&c, "ankle.k_a").unwrap(), 50.0);
        assert_eq!(get(&c, "walker.ankle.k_b").unwrap(), 90.0);
        assert_eq!(get(&c, "hip_torque.a").unwrap(), 3.811);
        let tie = Tie::parse("ankle.k_b = 1.8 * ankle.k_a").unwrap();
        assert_eq!((tie.factor, tie.offset), (1.8, 0.0));
        set_with_ties(&mut c, &[("ankle.k_a".into(), 30.0)], &[tie]).unwrap();
        assert_eq!(get(&c, "ankle.k_a").unwrap(), 30.0);
        assert!((get(&c, "ankle.k_b").unwrap() - 54.0).abs() < 1e-12);
        let t2 = Tie::parse("ankle.k_b = ankle.k_a*2 - 5").unwrap();
        assert_eq!((t2.factor, t2.offset), (2.0, -5.0));
        assert!(matches!(
            get(&c, "ankle.k_z"),
            Err(ParamError::NoSuchField { .. })
        ));
        assert!(matches!(
            set(&mut c, "thigh.mass", -1.0),
            Err(ParamError::Invalid { .. })
        ));
        assert!(Tie::parse("k_b 1.8").is_err());
    }

    /// Issue 11 item 7: a failure is blamed on the field that fails, not the first one set.
    #[test]
    fn set_many_names_the_field_that_fails() {
        let c = WalkerConfig::preset("gait2").unwrap();
        let values = [
            ("ankle.k_a".to_string(), 30.0),
            ("thigh.mass".to_string(), -1.0),
            ("ankle.k_b".to_string(), 40.0),
        ];
        let mut d = c.clone();
        match set_many(&mut d, &values) {
            Err(ParamError::Invalid { path, value, .. }) => {
                assert_eq!((path.as_str(), value), ("thigh.mass", -1.0));
            }
            other => panic!("expected Invalid, got {other:?}"),
        }
        assert_eq!(d, c, "a refused setting leaves the configuration as it was");
        let mut d = c.clone();
        let e = set_many(
            &mut d,
            &[("ankle.k_a".into(), 30.0), ("walker.gravity".into(), -9.81)],
        )
        .unwrap_err();
        assert!(
            matches!(&e, ParamError::Invalid { path, .. } if path == "walker.gravity"),
            "{e:?}"
        );
        let mut d = c.clone();
        let e = set_with_ties(
            &mut d,
            &[("ankle.k_a".into(), 30.0)],
            &[Tie::parse("thigh.mass = -1 * ankle.k_a").unwrap()],
        )
        .unwrap_err();
        assert!(
            matches!(&e, ParamError::Invalid { path, .. } if path == "thigh.mass"),
            "{e:?}"
        );
    }
}
