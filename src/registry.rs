//! The planner types a scene may name: one explicit [`Registry`] value, built once and
//! passed to whatever reads scenes (bevy_app-style: no global registry).
//!
//! A registry holds the planner types linked into this program (the built-ins and any
//! type an embedding crate registers with `#[typetag::serde(name = "...")]`; fixed at link
//! time) and the types of the plugin libraries loaded into it ([`Registry::load_plugin`],
//! [`Registry::load_env`] for `IPGSIM_PLUGIN_PATH`). Two registries may hold different
//! plugins; loading a library twice into one registry is a no-op.
//!
//! Reading a scene needs the registry inside serde's `Deserialize` of `planner:` maps,
//! which has no room for a context argument; [`Registry::scope`] makes the registry the
//! one those deserializers consult for the duration of one parse, on this thread only.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::planner::{linked_planner_types, linked_strategies};
use crate::plugin::{self, PluginError, PluginLibrary, PluginType};

/// The planner types available to scenes: linked ones and those of loaded plugins.
#[derive(Debug, Clone)]
pub struct Registry {
    // Shared (copy on write): a clone is two reference counts.
    linked: &'static [&'static str],
    libraries: Arc<BTreeMap<PathBuf, Arc<PluginLibrary>>>,
    plugin_types: Arc<BTreeMap<String, Arc<PluginType>>>,
}

impl Default for Registry {
    /// The linked planner types only (no plugins).
    fn default() -> Self {
        Self::linked()
    }
}

impl Registry {
    /// The planner types linked into this program: `blind`, `external`, `ipg`, `orca` and
    /// any registered by the embedding program with typetag.
    pub fn linked() -> Self {
        Self {
            linked: linked_planner_types(),
            libraries: Arc::default(),
            plugin_types: Arc::default(),
        }
    }

    /// The linked types and the plugins named by `IPGSIM_PLUGIN_PATH` (what the `ipgsim`
    /// binary starts with).
    pub fn from_env() -> Result<Self, PluginError> {
        let mut r = Self::linked();
        r.load_env()?;
        Ok(r)
    }

    /// Loads a plugin library and registers its planner types. A file already loaded into
    /// this registry is returned again; a type name that is already taken (by a linked
    /// type or another plugin) is an error naming both sources, and nothing is registered.
    pub fn load_plugin(
        &mut self,
        path: impl AsRef<Path>,
    ) -> Result<Arc<PluginLibrary>, PluginError> {
        let path = path.as_ref();
        if let Ok(canonical) = std::fs::canonicalize(path)
            && let Some(lib) = self.libraries.get(&canonical)
        {
            return Ok(lib.clone());
        }
        let (lib, types) = plugin::open(path)?;
        let shown = lib.path.display().to_string();
        for (k, t) in types.iter().enumerate() {
            let n = t.name.as_str();
            let first = if self.linked.contains(&n) {
                Some("ipgsim itself (a built-in or linked planner type)".to_string())
            } else if let Some(t) = self.plugin_types.get(n) {
                Some(format!("plugin {}", t.library.path.display()))
            } else if types[..k].iter().any(|e| e.name == n) {
                Some(format!("plugin {shown}"))
            } else {
                None
            };
            if let Some(first) = first {
                return Err(PluginError::Duplicate {
                    name: n.to_string(),
                    first,
                    second: format!("plugin {shown}"),
                });
            }
        }
        let plugin_types = Arc::make_mut(&mut self.plugin_types);
        for t in types {
            plugin_types.insert(t.name.clone(), Arc::new(t));
        }
        Arc::make_mut(&mut self.libraries).insert(lib.path.clone(), lib.clone());
        Ok(lib)
    }

    /// Loads the plugins named by `IPGSIM_PLUGIN_PATH`: library files and folders (every
    /// `.so`/`.dylib`/`.dll` in a folder, in name order), separated like `PATH`.
    pub fn load_env(&mut self) -> Result<Vec<Arc<PluginLibrary>>, PluginError> {
        let Some(var) = std::env::var_os("IPGSIM_PLUGIN_PATH") else {
            return Ok(Vec::new());
        };
        let mut out = Vec::new();
        for entry in std::env::split_paths(&var) {
            if entry.as_os_str().is_empty() {
                continue;
            }
            if entry.is_dir() {
                let mut files: Vec<PathBuf> = std::fs::read_dir(&entry)
                    .map_err(|e| PluginError::Open {
                        path: entry.display().to_string(),
                        message: e.to_string(),
                    })?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| {
                        p.extension()
                            .is_some_and(|x| x == std::env::consts::DLL_EXTENSION)
                    })
                    .collect();
                files.sort();
                for f in files {
                    out.push(self.load_plugin(&f)?);
                }
            } else {
                out.push(self.load_plugin(&entry)?);
            }
        }
        Ok(out)
    }

    /// Every planner type name: the linked ones (sorted), then the plugin ones (sorted).
    pub fn names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.linked.iter().map(|s| s.to_string()).collect();
        names.extend(self.plugin_types.keys().cloned());
        names
    }

    /// The behaviour strategies the linked planner types can switch off (for ablations,
    /// [`crate::planner::PlannerConfig::strategies`]), each once, in the order the types
    /// (sorted) list them.
    pub fn strategies(&self) -> &'static [&'static str] {
        linked_strategies()
    }

    /// True if `name` is a planner type linked into this program.
    pub fn is_linked(&self, name: &str) -> bool {
        self.linked.contains(&name)
    }

    /// The plugin planner type called `name`, if a loaded plugin defines it.
    pub fn plugin_type(&self, name: &str) -> Option<&Arc<PluginType>> {
        self.plugin_types.get(name)
    }

    /// The plugin planner types, by name.
    pub fn plugin_types(&self) -> impl Iterator<Item = &Arc<PluginType>> {
        self.plugin_types.values()
    }

    /// The loaded plugin libraries, by path.
    pub fn libraries(&self) -> impl Iterator<Item = &Arc<PluginLibrary>> {
        self.libraries.values()
    }

    /// Runs `f` with this registry as the one `planner:` maps are read with on this
    /// thread (scopes nest; the previous one is restored, also on panic).
    pub fn scope<T>(&self, f: impl FnOnce() -> T) -> T {
        struct Pop;
        impl Drop for Pop {
            fn drop(&mut self) {
                CURRENT.with(|c| c.borrow_mut().pop());
            }
        }
        // A clone is two reference counts: the registry's data is shared.
        CURRENT.with(|c| c.borrow_mut().push(self.clone()));
        let _pop = Pop;
        f()
    }

    /// Calls `f` with the registry of the innermost [`Registry::scope`] on this thread, or
    /// with the linked types when there is none.
    pub(crate) fn with_current<T>(f: impl FnOnce(&Registry) -> T) -> T {
        let current = CURRENT.with(|c| c.borrow().last().cloned());
        match current {
            Some(r) => f(&r),
            None => f(&Registry::linked()),
        }
    }
}

thread_local! {
    static CURRENT: RefCell<Vec<Registry>> = const { RefCell::new(Vec::new()) };
}
