//! A serde [`Deserializer`](serde::Deserializer) over the scenario tree
//! ([`super::tree`]). It tracks the dotted key of every value it hands out
//! (`tire.grooves.width_mm`, `effects.vibration.components[0].dz_rms_mm`) and
//! attaches that key and the value's origin to any error raised while
//! reading it, the way `serde_path_to_error` does for other formats.

use serde::de::{self, DeserializeSeed, IntoDeserializer, Visitor};

use super::error::DeError;
use super::tree::{Node, Table, V, join};

/// Reads `T` from a node at dotted key `key`.
pub(super) fn from_node<T: de::DeserializeOwned>(node: &Node, key: &str) -> Result<T, DeError> {
    T::deserialize(NodeDe { node, key })
}

/// Reads `T` from a table's entries at dotted key `key`.
pub(super) fn from_table<T: de::DeserializeOwned>(
    table: &Table,
    key: &str,
    origin: Option<&super::tree::Origin>,
) -> Result<T, DeError> {
    T::deserialize(TableDe { table, key }).map_err(|e| e.at(key, origin))
}

struct NodeDe<'a> {
    node: &'a Node,
    key: &'a str,
}

struct TableDe<'a> {
    table: &'a Table,
    key: &'a str,
}

impl<'de> de::Deserializer<'de> for TableDe<'_> {
    type Error = DeError;

    fn deserialize_any<W: Visitor<'de>>(self, visitor: W) -> Result<W::Value, DeError> {
        visitor.visit_map(Entries {
            iter: self.table.iter(),
            key: self.key,
            value: None,
        })
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map struct enum identifier ignored_any
    }
}

impl<'de> de::Deserializer<'de> for NodeDe<'_> {
    type Error = DeError;

    fn deserialize_any<W: Visitor<'de>>(self, visitor: W) -> Result<W::Value, DeError> {
        let r = match &self.node.v {
            V::Int(i) => visitor.visit_i64(*i),
            V::Float(f) => visitor.visit_f64(*f),
            V::Str(s) => visitor.visit_str(s),
            V::Bool(b) => visitor.visit_bool(*b),
            V::Array(a) => visitor.visit_seq(Elements {
                iter: a.iter().enumerate(),
                key: self.key,
            }),
            V::Table(t) => visitor.visit_map(Entries {
                iter: t.iter(),
                key: self.key,
                value: None,
            }),
            V::Datetime => Err(de::Error::invalid_type(
                de::Unexpected::Other("a datetime"),
                &visitor,
            )),
        };
        r.map_err(|e| e.at(self.key, self.node.origin.as_ref()))
    }

    fn deserialize_option<W: Visitor<'de>>(self, visitor: W) -> Result<W::Value, DeError> {
        // A key that is written has a value; absent keys never get here.
        visitor.visit_some(self)
    }

    fn deserialize_newtype_struct<W: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: W,
    ) -> Result<W::Value, DeError> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<W: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: W,
    ) -> Result<W::Value, DeError> {
        match &self.node.v {
            V::Str(s) => visitor
                .visit_enum(s.as_str().into_deserializer())
                .map_err(|e: DeError| e.at(self.key, self.node.origin.as_ref())),
            _ => self.deserialize_any(visitor),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map struct
        identifier ignored_any
    }
}

struct Elements<'a, I> {
    iter: I,
    key: &'a str,
}

impl<'de, 'a, I: Iterator<Item = (usize, &'a Node)>> de::SeqAccess<'de> for Elements<'a, I> {
    type Error = DeError;

    fn next_element_seed<S: DeserializeSeed<'de>>(
        &mut self,
        seed: S,
    ) -> Result<Option<S::Value>, DeError> {
        let Some((i, node)) = self.iter.next() else {
            return Ok(None);
        };
        let key = format!("{}[{i}]", self.key);
        seed.deserialize(NodeDe { node, key: &key }).map(Some)
    }
}

struct Entries<'a, I> {
    iter: I,
    key: &'a str,
    value: Option<(String, &'a Node)>,
}

impl<'de, 'a, I: Iterator<Item = &'a (String, Node)>> de::MapAccess<'de> for Entries<'a, I> {
    type Error = DeError;

    fn next_key_seed<S: DeserializeSeed<'de>>(
        &mut self,
        seed: S,
    ) -> Result<Option<S::Value>, DeError> {
        let Some((k, node)) = self.iter.next() else {
            return Ok(None);
        };
        let key = join(self.key, k);
        let r = seed
            .deserialize(k.as_str().into_deserializer())
            .map_err(|e: DeError| e.at(&key, node.origin.as_ref()));
        self.value = Some((key, node));
        r.map(Some)
    }

    fn next_value_seed<S: DeserializeSeed<'de>>(&mut self, seed: S) -> Result<S::Value, DeError> {
        let Some((key, node)) = self.value.take() else {
            return Err(de::Error::custom("a value without its key"));
        };
        seed.deserialize(NodeDe { node, key: &key })
    }
}
