//! From a sweep to its members: every point of the grid (or every sampled point), each a
//! complete scene that differs from the base only in the varied keys, checked by the scene
//! parser and validator before anything runs.

use std::collections::BTreeMap;

use super::spec::{Method, Range, Spacing, Sweep, Values, number};
use crate::draw::number::sig;

/// One member: its index, readable name and the value of every varied key.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub index: usize,
    pub name: String,
    pub values: BTreeMap<String, toml::Value>,
}

/// The members of `sweep`, in a stable order: on a grid the product of every key's values
/// with the last key (in sorted order) varying fastest; sampled, the draws of a
/// [`SplitMix64`] stream seeded with `sampling.seed`, so the same file gives the same
/// members on every machine and every version.
pub fn points(sweep: &Sweep) -> Vec<Point> {
    let keys: Vec<&String> = sweep.vary.keys().collect();
    let rows: Vec<Vec<toml::Value>> = match &sweep.sampling {
        None => {
            let axes: Vec<Vec<toml::Value>> = keys.iter().map(|k| grid_values(&sweep.vary[*k])).collect();
            let mut rows = vec![Vec::new()];
            for axis in &axes {
                rows = rows.into_iter().flat_map(|r| axis.iter().map(move |v| [r.clone(), vec![v.clone()]].concat())).collect();
            }
            rows
        }
        Some(s) => {
            let n = s.members as usize;
            let mut rng = SplitMix64(s.seed);
            let columns: Vec<Vec<toml::Value>> = keys
                .iter()
                .map(|k| {
                    let u = match s.method {
                        Method::LatinHypercube => {
                            let strata = rng.permutation(n);
                            strata.iter().map(|&k| (k as f64 + rng.unit()) / n as f64).collect::<Vec<_>>()
                        }
                        Method::Random => (0..n).map(|_| rng.unit()).collect(),
                    };
                    u.into_iter().map(|u| sample(&sweep.vary[*k], u)).collect()
                })
                .collect();
            (0..n).map(|i| columns.iter().map(|c| c[i].clone()).collect()).collect()
        }
    };
    let width = rows.len().saturating_sub(1).to_string().len().max(3);
    let labels = short_labels(&keys);
    rows.into_iter()
        .enumerate()
        .map(|(index, row)| {
            let mut name = format!("{index:0width$}");
            for (label, v) in labels.iter().zip(&row) {
                name.push('_');
                name.push_str(label);
                name.push_str(&value_label(v));
            }
            // Long names (many keys, long strings) keep the index and the first labels.
            if name.len() > 96 {
                name.truncate(96);
                while !name.is_char_boundary(name.len()) {
                    name.pop();
                }
            }
            let values = keys.iter().zip(&row).map(|(k, v)| (k.to_string(), v.clone())).collect();
            Point { index, name, values }
        })
        .collect()
}

/// The grid values of one key.
fn grid_values(v: &Values) -> Vec<toml::Value> {
    match v {
        Values::List(l) => l.clone(),
        Values::Range(r) => {
            let n = r.count.unwrap_or(1) as usize;
            (0..n).map(|i| at(r, if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 })).collect()
        }
    }
}

/// The value at `u` in [0, 1) of a key's values: a list's element of that stratum, or the
/// range's point.
fn sample(v: &Values, u: f64) -> toml::Value {
    match v {
        Values::List(l) => l[((u * l.len() as f64) as usize).min(l.len() - 1)].clone(),
        Values::Range(r) => at(r, u),
    }
}

/// The point at fraction `u` of a range (linear or logarithmic); an integer when both
/// ends are written as integers (rounded), so integer keys can be varied by a range.
fn at(r: &Range, u: f64) -> toml::Value {
    let (a, b) = (number(&r.from).unwrap_or(0.0), number(&r.to).unwrap_or(0.0));
    let x = match r.spacing {
        Spacing::Linear => a + u * (b - a),
        Spacing::Log => (a.ln() + u * (b.ln() - a.ln())).exp(),
    };
    // The ends exactly, not a rounding of them.
    let x = if u == 0.0 {
        a
    } else if u == 1.0 {
        b
    } else {
        x
    };
    match (&r.from, &r.to) {
        (toml::Value::Integer(_), toml::Value::Integer(_)) => toml::Value::Integer(x.round() as i64),
        _ => toml::Value::Float(x),
    }
}

/// Each key's label in member names: its last segment (`walls.friction` -> `friction`),
/// or the whole key with dots as dashes where two keys share a last segment.
fn short_labels(keys: &[&String]) -> Vec<String> {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).split('[').next().unwrap_or(k).to_string();
    keys.iter()
        .map(|k| {
            let l = last(k);
            let label = if keys.iter().filter(|o| last(o) == l).count() > 1 { k.replace('.', "-") } else { l };
            label.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '-' }).collect()
        })
        .collect()
}

/// A value as it reads in a file name: numbers with 4 significant digits, strings and
/// arrays cut to file-name characters.
fn value_label(v: &toml::Value) -> String {
    match v {
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => sig(*f, 4),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::String(s) => clean(s),
        toml::Value::Array(a) => a.iter().map(value_label).collect::<Vec<_>>().join("x"),
        other => clean(&other.to_string()),
    }
}

fn clean(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '-' { c } else { '-' }).collect()
}

/// Sets the dotted `key` (`walls.friction`, `fluid[0].max`) of a scene table to `value`,
/// creating tables on the way (the scene parser then refuses a key that is not a scene key).
pub fn set(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("\"{key}\" is not a dotted scene key (like walls.friction or fluid[0].max)"));
    }
    let mut here = table;
    for (i, part) in parts.iter().enumerate() {
        let (name, index) = split_index(part).ok_or_else(|| format!("\"{part}\" in \"{key}\": write an array element as name[N]"))?;
        let last = i + 1 == parts.len();
        match index {
            None if last => {
                here.insert(name.to_string(), value);
                return Ok(());
            }
            None => {
                let next = here.entry(name.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
                here = next.as_table_mut().ok_or_else(|| format!("\"{key}\": {name} is not a table in the base scene"))?;
            }
            Some(n) => {
                let arr = here
                    .get_mut(name)
                    .and_then(|v| v.as_array_mut())
                    .ok_or_else(|| format!("\"{key}\": the base scene has no array {name}"))?;
                let len = arr.len();
                let slot = arr.get_mut(n).ok_or_else(|| format!("\"{key}\": the base scene's {name} has {len} (indices 0 to {})", len.saturating_sub(1)))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                here = slot.as_table_mut().ok_or_else(|| format!("\"{key}\": {name}[{n}] is not a table in the base scene"))?;
            }
        }
    }
    Ok(())
}

/// The value at a dotted key, if the table has it.
pub fn get<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut here: Option<&toml::Value> = None;
    let mut table = Some(table);
    for part in key.split('.') {
        let (name, index) = split_index(part)?;
        let v = table?.get(name)?;
        let v = match index {
            Some(n) => v.as_array()?.get(n)?,
            None => v,
        };
        here = Some(v);
        table = v.as_table();
    }
    here
}

fn split_index(part: &str) -> Option<(&str, Option<usize>)> {
    match part.split_once('[') {
        None => Some((part, None)),
        Some((name, rest)) => {
            let n = rest.strip_suffix(']')?.parse().ok()?;
            (!name.is_empty()).then_some((name, Some(n)))
        }
    }
}

/// Steele, Lea & Flood's SplitMix64: a tiny generator whose stream is fixed by its seed
/// alone (written here, so no crate update can change a sweep's members).
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A uniform random permutation of 0..n (Fisher-Yates).
    pub fn permutation(&mut self, n: usize) -> Vec<usize> {
        let mut p: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = (self.next() % (i as u64 + 1)) as usize;
            p.swap(i, j);
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Sweep {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn a_grid_is_the_product_with_the_last_key_fastest() {
        let s = sweep("base = \"b.toml\"\n[vary]\n\"walls.friction\" = [0.2, 0.4]\n\"walls.voellmy_xi\" = { from = 100.0, to = 1000.0, count = 3, spacing = \"log\" }\n");
        let p = points(&s);
        assert_eq!(p.len(), 6);
        assert_eq!(p[0].name, "000_friction0.2_voellmy_xi100");
        assert_eq!(p[1].name, "001_friction0.2_voellmy_xi316.2");
        assert_eq!(p[5].name, "005_friction0.4_voellmy_xi1000");
        assert_eq!(p[5].values["walls.voellmy_xi"], toml::Value::Float(1000.0));
    }

    #[test]
    fn latin_hypercube_uses_every_stratum_once_and_repeats_with_its_seed() {
        let text = "base = \"b.toml\"\n[vary]\n\"walls.friction\" = { from = 0.1, to = 0.5 }\n\"material.viscosity\" = { from = 1e-6, to = 1e-3, spacing = \"log\" }\n[sampling]\nmethod = \"latin-hypercube\"\nmembers = 10\nseed = 7\n";
        let (a, b) = (points(&sweep(text)), points(&sweep(text)));
        assert_eq!(a, b);
        let mut strata: Vec<usize> = a.iter().map(|p| ((number(&p.values["walls.friction"]).unwrap() - 0.1) / 0.04) as usize).collect();
        strata.sort();
        assert_eq!(strata, (0..10).collect::<Vec<_>>());
        let other = points(&sweep(&text.replace("seed = 7", "seed = 8")));
        assert_ne!(a, other);
    }

    #[test]
    fn keys_are_set_in_tables_and_arrays() {
        let mut t: toml::Table = toml::from_str("[walls]\nslip = \"free-slip\"\n[[fluid]]\nmin = [0, 0]\nmax = [1, 1]\n").unwrap();
        set(&mut t, "walls.friction", toml::Value::Float(0.3)).unwrap();
        set(&mut t, "fluid[0].max", toml::Value::Array(vec![2.into(), 1.into()])).unwrap();
        set(&mut t, "numerics.cfl", toml::Value::Float(0.2)).unwrap();
        assert_eq!(get(&t, "walls.friction"), Some(&toml::Value::Float(0.3)));
        assert_eq!(get(&t, "fluid[0].max").unwrap().as_array().unwrap().len(), 2);
        assert_eq!(get(&t, "numerics.cfl"), Some(&toml::Value::Float(0.2)));
        assert!(set(&mut t, "fluid[1].max", toml::Value::Float(1.0)).unwrap_err().contains("has 1 (indices 0 to 0)"));
        assert!(set(&mut t, "walls..friction", toml::Value::Float(1.0)).is_err());
    }
}
