//! Scenario values drawn once per sequence (DESIGN.md "Scenario file"): a
//! plain value or a distribution table, in the pattern of cargo's
//! `InheritableField<T>` (a value, or a table that says where the value
//! comes from).
//!
//! - [`Param`] (numbers): `6.0`, `{ uniform = [a, b] }`,
//!   `{ normal = [mean, sd] }`, `{ choice = [x, y, …] }`.
//! - [`Pick<T>`] (options such as `Surface`): `"asphalt"` or
//!   `{ choice = ["asphalt", "paving"] }`.
//!
//! Both read through one visitor ([`Written`]), which checks what the
//! distributions need: finite numbers, 2 arguments for `uniform`/`normal`,
//! ordered uniform bounds, a non-negative sd, a non-empty choice.

use std::fmt;
use std::marker::PhantomData;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::de::{self, DeserializeOwned, IntoDeserializer, MapAccess, Unexpected, Visitor};
use serde::{Deserialize, Serialize};

/// What a numeric value may be written as (in messages).
pub(super) const NUMBER_EXPECTED: &str = "a number or a distribution { uniform = [a, b] } / { normal = [mean, sd] } / { choice = [x, …] }";
/// What an option value may be written as (in messages).
const OPTION_EXPECTED: &str = "one of the listed strings or { choice = [...] } of them";

/// A number or a distribution drawn once per sequence.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// A fixed value.
    Fixed(f64),
    /// Uniform on `[a, b]`.
    Uniform(f64, f64),
    /// Normal with mean and standard deviation.
    Normal(f64, f64),
    /// One of the listed values, equally likely.
    Choice(Vec<f64>),
}

impl Serialize for Dist {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let (name, args): (&str, Vec<f64>) = match self {
            Dist::Fixed(x) => return s.serialize_f64(*x),
            Dist::Uniform(a, b) => ("uniform", vec![*a, *b]),
            Dist::Normal(a, b) => ("normal", vec![*a, *b]),
            Dist::Choice(v) => ("choice", v.clone()),
        };
        let mut m = s.serialize_map(Some(1))?;
        m.serialize_entry(name, &args)?;
        m.end()
    }
}

/// A numeric scenario parameter (serialised as `{ "dist": … }` in the
/// manifest).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Param {
    /// The value or distribution.
    pub dist: Dist,
}

impl Param {
    /// Whether this is the fixed value 0.
    pub fn is_zero(&self) -> bool {
        self.dist == Dist::Fixed(0.0)
    }

    /// A fixed value (the defaults).
    pub fn fixed(x: f64) -> Self {
        Self {
            dist: Dist::Fixed(x),
        }
    }

    /// Draws the value.
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> f64 {
        match &self.dist {
            Dist::Fixed(x) => *x,
            Dist::Uniform(a, b) => a + (b - a) * rng.random::<f64>(),
            Dist::Normal(m, sd) => match Normal::new(*m, *sd) {
                Ok(n) => n.sample(rng),
                Err(_) => *m,
            },
            Dist::Choice(v) => v[rng.random_range(0..v.len())],
        }
    }
}

impl<'de> Deserialize<'de> for Param {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let dist = match Written::<f64>::deserialize(d)? {
            Written::Value(x) => Dist::Fixed(x),
            Written::Uniform(a, b) => Dist::Uniform(a, b),
            Written::Normal(m, sd) => Dist::Normal(m, sd),
            Written::Choice(v) => Dist::Choice(v),
        };
        Ok(Self { dist })
    }
}

/// An option: fixed or one of several, drawn once per sequence.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Pick<T> {
    /// A fixed option.
    Fixed(T),
    /// One of the listed options, equally likely.
    Choice {
        /// The options.
        choice: Vec<T>,
    },
}

impl<T: Clone> Pick<T> {
    /// Draws the option (a choice consumes one draw, a fixed option none).
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> T {
        match self {
            Pick::Fixed(x) => x.clone(),
            Pick::Choice { choice } => choice[rng.random_range(0..choice.len())].clone(),
        }
    }
}

impl<'de, T: DeserializeOwned + 'static> Deserialize<'de> for Pick<T> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match Written::<T>::deserialize(d)? {
            Written::Value(x) => Ok(Pick::Fixed(x)),
            Written::Choice(choice) => Ok(Pick::Choice { choice }),
            // The visitor offers `uniform`/`normal` to numbers only.
            Written::Uniform(..) | Written::Normal(..) => {
                Err(de::Error::invalid_type(Unexpected::Map, &OPTION_EXPECTED))
            }
        }
    }
}

/// A value as written: plain or one of the distribution tables.
enum Written<T> {
    Value(T),
    Uniform(f64, f64),
    Normal(f64, f64),
    Choice(Vec<T>),
}

/// Whether `T` is the numeric case (numbers, `uniform`, `normal`).
fn is_number<T: 'static>() -> bool {
    std::any::TypeId::of::<T>() == std::any::TypeId::of::<f64>()
}

fn finite<E: de::Error>(x: f64) -> Result<f64, E> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(E::custom(format!("must be finite, got {x}")))
    }
}

/// A list of finite numbers (a distribution's arguments).
struct Numbers(Vec<f64>);

impl<'de> Deserialize<'de> for Numbers {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        v.into_iter()
            .map(finite)
            .collect::<Result<_, _>>()
            .map(Numbers)
    }
}

struct WrittenVisitor<T>(PhantomData<T>);

impl<T: 'static> WrittenVisitor<T> {
    fn number<E: de::Error>(&self, x: f64, unexp: Unexpected<'_>) -> Result<Written<T>, E>
    where
        T: DeserializeOwned,
    {
        if !is_number::<T>() {
            return Err(E::invalid_type(unexp, self));
        }
        let x = finite::<E>(x)?;
        T::deserialize(x.into_deserializer()).map(Written::Value)
    }
}

impl<'de, T: DeserializeOwned + 'static> Visitor<'de> for WrittenVisitor<T> {
    type Value = Written<T>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(if is_number::<T>() {
            NUMBER_EXPECTED
        } else {
            OPTION_EXPECTED
        })
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        self.number(v as f64, Unexpected::Signed(v))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        self.number(v as f64, Unexpected::Unsigned(v))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        self.number(v, Unexpected::Float(v))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        if is_number::<T>() {
            return Err(E::invalid_type(Unexpected::Str(v), &self));
        }
        T::deserialize(v.into_deserializer()).map(Written::Value)
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let Some(name) = map.next_key::<String>()? else {
            return Err(de::Error::invalid_type(Unexpected::Map, &self));
        };
        let written = match name.as_str() {
            "uniform" | "normal" if is_number::<T>() => {
                let Numbers(v) = map.next_value()?;
                if v.len() != 2 {
                    return Err(de::Error::custom(format!(
                        "`{name}` needs exactly 2 numbers, got {}",
                        v.len()
                    )));
                }
                if name == "uniform" {
                    if v[0] > v[1] {
                        return Err(de::Error::custom(format!(
                            "uniform bounds [{}, {}] are reversed",
                            v[0], v[1]
                        )));
                    }
                    Written::Uniform(v[0], v[1])
                } else {
                    if v[1] < 0.0 {
                        return Err(de::Error::custom(format!("normal sd {} is negative", v[1])));
                    }
                    Written::Normal(v[0], v[1])
                }
            }
            "choice" => {
                let v: Vec<T> = if is_number::<T>() {
                    let Numbers(v) = map.next_value()?;
                    v.into_iter()
                        .map(|x| T::deserialize(x.into_deserializer()))
                        .collect::<Result<_, _>>()?
                } else {
                    map.next_value()?
                };
                if v.is_empty() {
                    return Err(de::Error::custom("`choice` needs at least one value"));
                }
                Written::Choice(v)
            }
            _ => return Err(de::Error::invalid_type(Unexpected::Map, &self)),
        };
        if map.next_key::<de::IgnoredAny>()?.is_some() {
            return Err(de::Error::invalid_type(Unexpected::Map, &self));
        }
        Ok(written)
    }
}

impl<'de, T: DeserializeOwned + 'static> Deserialize<'de> for Written<T> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(WrittenVisitor(PhantomData))
    }
}
