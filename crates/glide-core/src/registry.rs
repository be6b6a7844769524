//! The explicit block registry: block type names, their documentation and the factories that build them.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use crate::block::Block;
use crate::params::{ParamError, Params};

/// Builds a block from its parameters.
pub type Factory = Arc<dyn Fn(&Params) -> Result<Box<dyn Block>, ParamError> + Send + Sync>;

/// Documentation of one parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDoc {
    /// Parameter name as written in a diagram.
    pub name: &'static str,
    /// Its type, e.g. `number`, `vector`, `string`.
    pub kind: &'static str,
    /// Default value as text, or `required`.
    pub default: &'static str,
    /// Units, or empty.
    pub units: &'static str,
    /// What it means.
    pub meaning: &'static str,
}

/// Documentation of one port.
#[derive(Clone, Debug, PartialEq)]
pub struct PortDoc {
    /// Port name.
    pub name: &'static str,
    /// Width, e.g. `1`, `n (inherited)`.
    pub width: &'static str,
    /// What it carries.
    pub meaning: &'static str,
}

/// Documentation of a block type, declared next to its code.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct BlockDoc {
    /// Category, e.g. `Sources`.
    pub category: &'static str,
    /// One-paragraph purpose.
    pub summary: &'static str,
    /// Parameters.
    pub params: Vec<ParamDoc>,
    /// Input ports.
    pub inputs: Vec<PortDoc>,
    /// Output ports.
    pub outputs: Vec<PortDoc>,
    /// Sample time behaviour.
    pub sample_time: &'static str,
    /// Direct feedthrough behaviour.
    pub feedthrough: &'static str,
}

impl BlockDoc {
    /// The error text for a parameter `name` that block type `ty` did not use: one it does not have
    /// (listing the ones it has), or a documented one that the other settings leave out (saying what it
    /// is for, e.g. a trapezoidal profile's `fraction` given with the quintic profile).
    pub fn unknown_param(&self, ty: &str, name: &str) -> String {
        if let Some(d) = self.params.iter().find(|d| d.name == name) {
            return format!(
                "{ty}'s `{name}` does not apply with the other settings given ({}: {})",
                d.name, d.meaning
            );
        }
        let known: Vec<&str> = self.params.iter().map(|d| d.name).collect();
        let known = if known.is_empty() {
            "none".to_string()
        } else {
            known.join(", ")
        };
        format!("{ty} has no parameter `{name}`; its parameters: {known}")
    }
}

/// A registered block type.
#[derive(Clone)]
pub struct BlockType {
    /// Type name as written in diagrams.
    pub name: String,
    /// Documentation.
    pub doc: BlockDoc,
    /// Factory.
    pub factory: Factory,
}

impl fmt::Debug for BlockType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BlockType")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// Errors from the registry.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RegistryError {
    /// A type name registered twice.
    #[error("block type `{0}` is registered twice")]
    Duplicate(String),
    /// A type name nobody registered.
    #[error("unknown block type `{name}`{}; known types: {}", nearest.as_ref().map(|n| format!(" (did you mean `{n}`?)")).unwrap_or_default(), known.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
        /// The closest known name, if any is close.
        nearest: Option<String>,
        /// Every known name.
        known: Vec<String>,
    },
}

/// Why [`Registry::build`] made no block.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// No such type.
    #[error(transparent)]
    Type(#[from] RegistryError),
    /// A parameter the factory refused, or one it does not know.
    #[error(transparent)]
    Param(ParamError),
}

/// Block types by name. Blocks are registered explicitly; a duplicate name is an error.
#[derive(Clone, Debug, Default)]
pub struct Registry {
    types: BTreeMap<String, BlockType>,
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Registry::default()
    }

    /// Registers a block type.
    pub fn register<F>(
        &mut self,
        name: &str,
        doc: BlockDoc,
        factory: F,
    ) -> Result<(), RegistryError>
    where
        F: Fn(&Params) -> Result<Box<dyn Block>, ParamError> + Send + Sync + 'static,
    {
        if self.types.contains_key(name) {
            return Err(RegistryError::Duplicate(name.to_string()));
        }
        // The documented defaults are the defaults: every call of the factory gets them.
        let defaults: Arc<[(&'static str, &'static str)]> =
            doc.params.iter().map(|d| (d.name, d.default)).collect();
        let factory = move |p: &Params| {
            p.set_defaults(Arc::clone(&defaults));
            factory(p)
        };
        self.types.insert(
            name.to_string(),
            BlockType {
                name: name.to_string(),
                doc,
                factory: Arc::new(factory),
            },
        );
        Ok(())
    }

    /// Marks a name as reserved by a front end (e.g. `Subsystem`) so no block can take it.
    pub fn reserve(&mut self, name: &str, doc: BlockDoc) -> Result<(), RegistryError> {
        let n = name.to_string();
        self.register(name, doc, move |_| {
            Err(ParamError::block(format!(
                "`{n}` is handled by the diagram loader"
            )))
        })
    }

    /// Looks a type up; an unknown name gives the known names and the nearest one.
    pub fn get(&self, name: &str) -> Result<&BlockType, RegistryError> {
        self.types.get(name).ok_or_else(|| {
            let known: Vec<String> = self.types.keys().cloned().collect();
            let nearest = known
                .iter()
                .map(|k| (edit_distance(&k.to_lowercase(), &name.to_lowercase()), k))
                .filter(|(d, k)| *d <= (k.len().max(name.len()) / 2).max(2))
                .min_by_key(|(d, _)| *d)
                .map(|(_, k)| k.clone());
            RegistryError::Unknown {
                name: name.to_string(),
                nearest,
                known,
            }
        })
    }

    /// Builds a block of type `name` from `params`: the factory's own checks, then every parameter the
    /// factory did not read is an error naming it and the type's documented parameters (as the diagram
    /// loader reports it, with its position, for diagrams).
    pub fn build(&self, name: &str, params: &Params) -> Result<Box<dyn Block>, BuildError> {
        let t = self.get(name)?;
        let block = (t.factory)(params).map_err(BuildError::Param)?;
        if let Some((p, span)) = params.unused().into_iter().next() {
            let message = t.doc.unknown_param(name, p);
            return Err(BuildError::Param(ParamError::param(p, Some(span), message)));
        }
        Ok(block)
    }

    /// All types, sorted by name.
    pub fn types(&self) -> impl Iterator<Item = &BlockType> {
        self.types.values()
    }

    /// Number of registered types.
    pub fn len(&self) -> usize {
        self.types.len()
    }

    /// Whether nothing is registered.
    pub fn is_empty(&self) -> bool {
        self.types.is_empty()
    }
}

/// Levenshtein distance between two strings (by characters).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_matches_hand_counts() {
        // kitten -> sitting is the textbook example with distance 3.
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("Gain", "Gain"), 0);
    }
}
