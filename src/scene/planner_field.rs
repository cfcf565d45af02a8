//! Reading `planner: {type: NAME, ...}`: a plugin type becomes a [`PluginConfig`], any
//! other type goes to typetag's registry, with the input replayed so that errors keep
//! their field paths and locations.

use std::sync::Arc;

use serde::de::value::{MapAccessDeserializer, StrDeserializer, StringDeserializer};
use serde::de::{self, DeserializeSeed, Deserializer, IntoDeserializer, MapAccess, Visitor};

use crate::planner::PlannerConfig;
use crate::plugin::{PluginConfig, PluginType};
use crate::registry::Registry;

/// `deserialize_with` for a planner field.
pub fn planner<'de, D: Deserializer<'de>>(d: D) -> Result<Arc<dyn PlannerConfig>, D::Error> {
    d.deserialize_map(PlannerVisitor)
}

/// A planner configuration from JSON (`{"type": NAME, ...}`), read with the registry in
/// scope ([`Registry::scope`]) as a scene's `planner:` is.
pub fn planner_from_json(
    json: serde_json::Value,
) -> Result<Arc<dyn PlannerConfig>, serde_json::Error> {
    planner(json)
}

/// `deserialize_with` for an optional planner field (with `#[serde(default)]`).
pub fn planner_opt<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Option<Arc<dyn PlannerConfig>>, D::Error> {
    planner(d).map(Some)
}

struct PlannerVisitor;

/// The `type` value, checked while the parser still points at it.
enum Tag {
    Plugin(Arc<PluginType>),
    Linked(String),
}

struct TagSeed;

impl<'de> DeserializeSeed<'de> for TagSeed {
    type Value = Tag;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Tag, D::Error> {
        let name = String::deserialize(d)?;
        let found = Registry::with_current(|r| {
            if let Some(t) = r.plugin_type(&name) {
                Ok(Tag::Plugin(t.clone()))
            } else if r.is_linked(&name) {
                Ok(Tag::Linked(name.clone()))
            } else {
                Err(r.names())
            }
        });
        let known = match found {
            Ok(tag) => return Ok(tag),
            Err(names) => names
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", "),
        };
        Err(de::Error::custom(format!(
            "unknown variant `{name}`, expected one of {known}"
        )))
    }
}

use serde::Deserialize;

impl<'de> Visitor<'de> for PlannerVisitor {
    type Value = Arc<dyn PlannerConfig>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a planner: a map with a `type`")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        // Fields before `type` (usually none) are kept as JSON values.
        let mut before: Vec<(String, serde_json::Value)> = Vec::new();
        let tag = loop {
            match map.next_key::<String>()? {
                Some(k) if k == "type" => break map.next_value_seed(TagSeed)?,
                Some(k) => {
                    let v = map.next_value::<serde_json::Value>()?;
                    before.push((k, v));
                }
                None => return Err(de::Error::missing_field("type")),
            }
        };
        match tag {
            Tag::Plugin(plugin_type) => {
                let mut config: serde_json::Map<String, serde_json::Value> =
                    before.into_iter().collect();
                while let Some(k) = map.next_key::<String>()? {
                    if config.contains_key(&k) {
                        return Err(de::Error::custom(format!("duplicate key `{k}`")));
                    }
                    let v = map.next_value::<serde_json::Value>()?;
                    config.insert(k, v);
                }
                Ok(Arc::new(PluginConfig {
                    plugin_type,
                    config,
                }))
            }
            Tag::Linked(name) => {
                let replay = Replay {
                    tag: Some(name),
                    before: before.into_iter(),
                    pending: None,
                    rest: map,
                };
                let b = Box::<dyn PlannerConfig>::deserialize(MapAccessDeserializer::new(replay))?;
                Ok(Arc::from(b))
            }
        }
    }
}

/// The planner map again, for typetag: `type` first, then the fields read before it,
/// then the rest straight from the parser.
struct Replay<A> {
    tag: Option<String>,
    before: std::vec::IntoIter<(String, serde_json::Value)>,
    pending: Option<Pending>,
    rest: A,
}

enum Pending {
    Tag(String),
    Value(serde_json::Value),
    Rest,
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for Replay<A> {
    type Error = A::Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, A::Error> {
        if let Some(tag) = self.tag.take() {
            self.pending = Some(Pending::Tag(tag));
            let key: StrDeserializer<'_, A::Error> = "type".into_deserializer();
            return seed.deserialize(key).map(Some);
        }
        if let Some((k, v)) = self.before.next() {
            self.pending = Some(Pending::Value(v));
            let key: StringDeserializer<A::Error> = k.into_deserializer();
            return seed.deserialize(key).map(Some);
        }
        self.pending = Some(Pending::Rest);
        self.rest.next_key_seed(seed)
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        match self.pending.take() {
            Some(Pending::Tag(tag)) => {
                let d: StringDeserializer<A::Error> = tag.into_deserializer();
                seed.deserialize(d)
            }
            Some(Pending::Value(v)) => seed.deserialize(v).map_err(de::Error::custom),
            Some(Pending::Rest) | None => self.rest.next_value_seed(seed),
        }
    }
}
