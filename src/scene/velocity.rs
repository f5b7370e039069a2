//! A fluid block's initial velocity: each component a number [m/s] or an expression of the
//! position x, y, z [m], so a scene can start a vortex (Taylor-Green), a shear layer or a
//! sheared inflow profile without code:
//!
//! ```toml
//! velocity = ["sin(2*PI*x) * cos(2*PI*y)", "-cos(2*PI*x) * sin(2*PI*y)"]
//! ```
//!
//! Expressions are parsed by the `exmex` crate (`+ - * / ^`, sin, cos, tan, exp, ln, log10,
//! sqrt, abs and the other functions of its float operators; the constants PI, TAU and E). They are checked when
//! the scene is validated (only x, y and z may appear) and evaluated once per particle at
//! its lattice position when the particles are placed; a value that is not finite there is
//! an error naming the key and the point.

use exmex::{Express, FlatEx};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use std::fmt;

/// One component: a number or an expression of x, y, z.
#[derive(Clone, Debug, PartialEq)]
pub enum Component {
    Value(f64),
    Expr(String),
}

/// A block's initial velocity, x, y and z components (z is 0 when a 2-D scene gives two).
#[derive(Clone, Debug, PartialEq)]
pub struct Velocity(pub [Component; 3]);

impl Default for Velocity {
    fn default() -> Self {
        Velocity::uniform([0.0; 3])
    }
}

impl Velocity {
    pub fn uniform(v: [f64; 3]) -> Self {
        Velocity(v.map(Component::Value))
    }

    /// The components parsed, or one line naming the component (`key[i]`) and what is
    /// wrong: a number that is not finite, an expression that does not parse, or one that
    /// uses a name other than x, y, z.
    pub fn compile(&self, key: &str) -> Result<VelocityField, String> {
        let mut out = [Compiled::Value(0.0), Compiled::Value(0.0), Compiled::Value(0.0)];
        for (i, c) in self.0.iter().enumerate() {
            out[i] = match c {
                Component::Value(v) if v.is_finite() => Compiled::Value(*v),
                Component::Value(v) => return Err(format!("{key}[{i}] = {v} must be a finite number")),
                Component::Expr(s) => compile_expr(&format!("{key}[{i}]"), s)?,
            };
        }
        Ok(VelocityField(out))
    }

    /// The component `i` when it is a number.
    pub fn value(&self, i: usize) -> Option<f64> {
        match self.0[i] {
            Component::Value(v) => Some(v),
            Component::Expr(_) => None,
        }
    }
}

fn compile_expr(key: &str, s: &str) -> Result<Compiled, String> {
    let hint = "give an expression of x, y, z in metres, e.g. \"0.1 * sin(2*PI*x/0.5)\"";
    let ex = exmex::parse::<f64>(s).map_err(|e| format!("{key} = \"{s}\" does not parse ({e}); {hint}"))?;
    let mut vars = Vec::new();
    for name in ex.var_names() {
        match name.as_str() {
            "x" => vars.push(0),
            "y" => vars.push(1),
            "z" => vars.push(2),
            other => return Err(format!("{key} = \"{s}\" uses `{other}`: only x, y and z (the position in m) may appear; write constants as numbers")),
        }
    }
    Ok(Compiled::Expr(Box::new(ex), vars))
}

/// A compiled component: the expression and, per variable in exmex's (alphabetical) order,
/// which coordinate it is.
#[derive(Clone, Debug)]
enum Compiled {
    Value(f64),
    Expr(Box<FlatEx<f64>>, Vec<usize>),
}

/// A block's velocity ready to evaluate at particle positions.
#[derive(Clone, Debug)]
pub struct VelocityField([Compiled; 3]);

impl VelocityField {
    /// The velocity at `x` [m]; an expression that fails or gives a value that is not finite
    /// there is an error naming the component.
    pub fn at(&self, key: &str, x: [f64; 3]) -> Result<[f64; 3], String> {
        let mut v = [0.0; 3];
        for (i, c) in self.0.iter().enumerate() {
            v[i] = match c {
                Compiled::Value(v) => *v,
                Compiled::Expr(ex, vars) => {
                    let args: Vec<f64> = vars.iter().map(|&a| x[a]).collect();
                    let at = || format!("{key}[{i}] at (x, y, z) = ({}, {}, {})", x[0], x[1], x[2]);
                    let r = ex.eval(&args).map_err(|e| format!("{}: {e}", at()))?;
                    if !r.is_finite() {
                        return Err(format!("{} is {r}; the expression must be finite over the whole block", at()));
                    }
                    r
                }
            };
        }
        Ok(v)
    }
}

impl Serialize for Component {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Component::Value(v) => s.serialize_f64(*v),
            Component::Expr(e) => s.serialize_str(e),
        }
    }
}

impl<'de> Deserialize<'de> for Component {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Component;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number in m/s or an expression of x, y, z in quotes")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Component, E> {
                Ok(Component::Value(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Component, E> {
                Ok(Component::Value(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Component, E> {
                Ok(Component::Value(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Component, E> {
                Ok(Component::Expr(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

impl Serialize for Velocity {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Velocity {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Velocity;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("[x, y, z] (or [x, y] in a 2-D scene), each a number in m/s or an expression of x, y, z in quotes")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Velocity, A::Error> {
                let mut c = Vec::new();
                while let Some(x) = seq.next_element::<Component>()? {
                    c.push(x);
                }
                let n = c.len();
                let mut it = c.into_iter();
                match n {
                    2 | 3 => {
                        let x = it.next().unwrap_or(Component::Value(0.0));
                        let y = it.next().unwrap_or(Component::Value(0.0));
                        let z = it.next().unwrap_or(Component::Value(0.0));
                        Ok(Velocity([x, y, z]))
                    }
                    _ => Err(de::Error::custom(format!("a vector of {n} components; give [x, y, z] (or [x, y] in a 2-D scene)"))),
                }
            }
        }
        d.deserialize_seq(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(t: &str) -> Result<Velocity, String> {
        #[derive(Deserialize)]
        struct W {
            velocity: Velocity,
        }
        toml::from_str::<W>(t).map(|w| w.velocity).map_err(|e| e.to_string())
    }

    #[test]
    fn numbers_and_expressions_mix() {
        let v = parse("velocity = [1, \"2*x + y^2 - z\", 0.5]").unwrap();
        let f = v.compile("fluid[0].velocity").unwrap();
        assert_eq!(f.at("k", [1.0, 3.0, 2.0]).unwrap(), [1.0, 9.0, 0.5]);
        let v = parse("velocity = [\"sin(2*PI*x)*cos(2*PI*y)\", \"-cos(2*PI*x)*sin(2*PI*y)\"]").unwrap();
        let f = v.compile("k").unwrap();
        let u = f.at("k", [0.25, 0.0, 0.0]).unwrap();
        assert!((u[0] - 1.0).abs() < 1e-15 && u[1].abs() < 1e-15 && u[2] == 0.0, "{u:?}");
    }

    #[test]
    fn bad_components_say_which_and_why() {
        let e = Velocity(["1".into(), "x*".into(), "0".into()].map(Component::Expr)).compile("fluid[2].velocity").unwrap_err();
        assert!(e.starts_with("fluid[2].velocity[1] = \"x*\" does not parse"), "{e}");
        let e = Velocity(["U*sin(x)".into(), "0".into(), "0".into()].map(Component::Expr)).compile("fluid[0].velocity").unwrap_err();
        assert!(e.contains("fluid[0].velocity[0]") && e.contains("`U`") && e.contains("only x, y and z"), "{e}");
        let f = Velocity(["1/x".into(), "0".into(), "0".into()].map(Component::Expr)).compile("v").unwrap();
        let e = f.at("v", [0.0, 1.0, 0.0]).unwrap_err();
        assert!(e.contains("v[0] at (x, y, z) = (0, 1, 0) is inf"), "{e}");
        assert!(parse("velocity = [1]").unwrap_err().contains("a vector of 1 components"));
        assert!(parse("velocity = [true, 1]").unwrap_err().contains("a number in m/s or an expression"));
    }

    #[test]
    fn round_trips_through_toml() {
        #[derive(Serialize, Deserialize)]
        struct W {
            velocity: Velocity,
        }
        let v = parse("velocity = [1.5, \"x\", 0]").unwrap();
        let t = toml::to_string(&W { velocity: v.clone() }).unwrap();
        assert_eq!(parse(&t).unwrap(), v);
    }
}
