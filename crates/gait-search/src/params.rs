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

/// Set several fields at once, then validate.
pub fn set_many(config: &mut WalkerConfig, values: &[(String, f64)]) -> Result<(), ParamError> {
    let mut v = serde_json::to_value(&*config).map_err(|_| ParamError::NoSuchField {
        path: String::new(),
    })?;
    for (path, value) in values {
        let slot = lookup(&mut v, &full_path(path))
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
    let (path, value) = values.first().cloned().unwrap_or_default();
    let new: WalkerConfig = serde_json::from_value(v).map_err(|e| ParamError::Invalid {
        path: path.clone(),
        value,
        reason: e.to_string(),
    })?;
    new.validate().map_err(|e| ParamError::Invalid {
        path,
        value,
        reason: e.to_string(),
    })?;
    *config = new;
    Ok(())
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
}
