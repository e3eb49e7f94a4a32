//! The plugin registry: the built-in deformers and animation sources, linked statically, and
//! those of plugins loaded from dynamic libraries.
//!
//! Each library is opened with `lib_header_from_path` and `init_root_module`, not
//! `RootModule::load_from_file`: abi_stable keeps one root module per type for the whole
//! process, so the second library loaded that way would silently be the first one again.
//! Libraries are never unloaded (abi_stable's rule: their code may still be referenced).

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use abi_stable::library::{LibraryError, lib_header_from_path};
use abi_stable::std_types::RVec;
use xface_plugin_api::ffi::{
    DynamicDeformer, DynamicSourceFactory, FfiDeformerBox, FfiSourceFactoryBox, PLUGIN_ABI_VERSION,
    PluginLibraryRef,
};
use xface_plugin_api::{Deformer, PluginInfo, SourceFactory};

use crate::diag::nearest;

mod c_abi;
mod c_sources;
pub use c_abi::{C_ABI_VERSION, PYTHON_BRIDGE_VARIABLE, in_process_deformer};

/// Where a deformer comes from.
#[derive(Clone, PartialEq, Eq, Debug)]
pub enum Origin {
    /// Linked into the host.
    BuiltIn,
    /// Loaded from this dynamic library.
    Library(PathBuf),
    /// Given by the program that embeds the host (e.g. a Python object, through the `xface`
    /// package), as it names it.
    Program(String),
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::BuiltIn => f.write_str("built-in"),
            Origin::Library(path) => write!(f, "{}", path.display()),
            Origin::Program(what) => f.write_str(what),
        }
    }
}

/// A deformer, what it says of itself, and where it came from.
#[derive(Clone)]
pub struct DeformerEntry {
    /// The deformer.
    pub deformer: Arc<dyn Deformer>,
    /// Its name, version, description and params, asked once when it was registered.
    pub info: PluginInfo,
    /// Its origin.
    pub origin: Origin,
}

/// An animation source factory, what it says of itself, and where it came from.
#[derive(Clone)]
pub struct SourceEntry {
    /// The factory.
    pub factory: Arc<dyn SourceFactory>,
    /// Its name, version, description and params, asked once when it was registered.
    pub info: PluginInfo,
    /// Its origin.
    pub origin: Origin,
}

/// Why a plugin library could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum PluginError {
    /// The path does not exist.
    #[error("plugin {0}: no such file")]
    Missing(PathBuf),
    /// The file is not a loadable dynamic library.
    #[error("plugin {path}: not a loadable library: {reason}")]
    NotALibrary {
        /// The file.
        path: PathBuf,
        /// The loader's reason.
        reason: String,
    },
    /// The library is not an Xface-rs plugin.
    #[error(
        "plugin {0}: not an Xface-rs plugin (it exports no Xface-rs root module; was it built with export_deformers!?)"
    )]
    NotAPlugin(PathBuf),
    /// The plugin was built for another plugin ABI version.
    #[error(
        "plugin {path}: built for plugin ABI {plugin}, but this host speaks plugin ABI {host}; rebuild the plugin against xface-plugin-api {host}"
    )]
    WrongVersion {
        /// The library.
        path: PathBuf,
        /// The plugin's ABI version.
        plugin: String,
        /// The host's ABI version.
        host: String,
    },
    /// A C plugin built against another version of `xface_deformer.h`.
    #[error(
        "plugin {path}: built against xface_deformer.h version {plugin}, but this host reads version {host}; rebuild it against this host's plugins/c/xface_deformer.h"
    )]
    WrongCVersion {
        /// The library.
        path: PathBuf,
        /// The version it was built against.
        plugin: u32,
        /// The version this host reads.
        host: u32,
    },
    /// The plugin's types do not have the host's layout.
    #[error(
        "plugin {path}: its plugin interface does not match this host's (built against a different xface-plugin-api or abi_stable): {reason}"
    )]
    WrongLayout {
        /// The library.
        path: PathBuf,
        /// What differs.
        reason: String,
    },
    /// A deformer or source of that name is already registered.
    #[error(
        "plugin {path}: {kind} `{name}` is already provided by {existing}; a name can be registered once"
    )]
    Duplicate {
        /// `deformer` or `source`.
        kind: &'static str,
        /// The library.
        path: PathBuf,
        /// The deformer's name.
        name: String,
        /// Where the first one came from.
        existing: Origin,
    },
    /// A deformer or source of the library could not say what it is (its `info` panicked).
    #[error("plugin {path}: {reason}")]
    Broken {
        /// The library.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// Another failure of the loader.
    #[error("plugin {path}: {reason}")]
    Other {
        /// The library.
        path: PathBuf,
        /// The loader's message.
        reason: String,
    },
}

/// A name the registry does not know.
#[derive(Clone, PartialEq, Eq, Debug, thiserror::Error)]
#[error("unknown {kind} `{name}`{}; known {kind}s: {}", .suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default(), .known.join(", "))]
pub struct UnknownName {
    /// `deformer` or `source`.
    pub kind: &'static str,
    /// The name asked for.
    pub name: String,
    /// A close known name.
    pub suggestion: Option<String>,
    /// Every known name.
    pub known: Vec<String>,
}

/// The deformers and animation sources a host can use, by name.
///
/// Deformers and sources are kept alike: `deformers()`/`sources()` list them,
/// `deformer(name)`/`source(name)` find one, `register_deformer`/`register_source` add one.
#[derive(Clone, Default)]
pub struct Registry {
    deformers: Vec<DeformerEntry>,
    sources: Vec<SourceEntry>,
}

/// The environment variable listing folders of plugin libraries (like `PATH`).
pub(crate) const PLUGIN_PATH_VARIABLE: &str = "XFACE_PLUGIN_PATH";

impl Registry {
    /// No deformers and no sources.
    pub fn empty() -> Registry {
        Registry::default()
    }

    /// Adds a built-in deformer (the built-in group, `animation::with_builtins`, adds them to an
    /// empty registry: their names are distinct, so nothing is checked).
    pub(crate) fn push_builtin_deformer(&mut self, deformer: Arc<dyn Deformer>) {
        self.deformers.push(DeformerEntry {
            info: deformer.info(),
            deformer,
            origin: Origin::BuiltIn,
        });
    }

    /// Adds a built-in source (as [`Registry::push_builtin_deformer`]).
    pub(crate) fn push_builtin_source(&mut self, factory: Arc<dyn SourceFactory>) {
        self.sources.push(SourceEntry {
            info: factory.info(),
            factory,
            origin: Origin::BuiltIn,
        });
    }

    /// The built-ins, then the libraries in `XFACE_PLUGIN_PATH`, then `libraries`: what the
    /// `xface` command uses. A library in `libraries` must load; the failures of those found
    /// on the path are returned, and those libraries skipped.
    pub fn with_plugins(
        libraries: &[PathBuf],
    ) -> Result<(Registry, Vec<PluginError>), PluginError> {
        let mut registry = Registry::with_builtins();
        let skipped = registry.load_plugin_path();
        for path in libraries {
            registry.load_library(path)?;
        }
        Ok((registry, skipped))
    }

    /// Every deformer, in registration order.
    pub fn deformers(&self) -> &[DeformerEntry] {
        &self.deformers
    }

    /// The deformer with this name.
    pub(crate) fn deformer(&self, name: &str) -> Result<&DeformerEntry, UnknownName> {
        find(&self.deformers, "deformer", name)
    }

    /// Adds a deformer (e.g. a static plugin of one's own). Fails if the name is taken.
    pub fn register_deformer(
        &mut self,
        deformer: Arc<dyn Deformer>,
        origin: Origin,
    ) -> Result<(), PluginError> {
        let entry = DeformerEntry {
            info: deformer.info(),
            deformer,
            origin,
        };
        self.check_deformer(&entry.info.name, &entry.origin, &[])?;
        self.deformers.push(entry);
        Ok(())
    }

    /// Every animation source, in registration order.
    pub fn sources(&self) -> &[SourceEntry] {
        &self.sources
    }

    /// The animation source with this name.
    pub fn source(&self, name: &str) -> Result<&SourceEntry, UnknownName> {
        find(&self.sources, "source", name)
    }

    /// Adds an animation source (e.g. a static plugin of one's own). Fails if the name is
    /// taken.
    pub fn register_source(
        &mut self,
        factory: Arc<dyn SourceFactory>,
        origin: Origin,
    ) -> Result<(), PluginError> {
        let entry = SourceEntry {
            info: factory.info(),
            factory,
            origin,
        };
        self.check_source(&entry.info.name, &entry.origin, &[])?;
        self.sources.push(entry);
        Ok(())
    }

    /// Fails when a deformer of this name is registered, or among `pending`.
    fn check_deformer(
        &self,
        name: &str,
        origin: &Origin,
        pending: &[DeformerEntry],
    ) -> Result<(), PluginError> {
        unique(
            self.deformers.iter().chain(pending),
            "deformer",
            name,
            origin,
        )
    }

    /// Fails when a source of this name is registered, or among `pending`.
    fn check_source(
        &self,
        name: &str,
        origin: &Origin,
        pending: &[SourceEntry],
    ) -> Result<(), PluginError> {
        unique(self.sources.iter().chain(pending), "source", name, origin)
    }

    /// Loads a plugin — a Rust library (abi_stable), a C one (`xface_deformer.h`), or a Python
    /// module (`.py`, through the Python bridge) — and registers its deformers and sources;
    /// returns their names. All or nothing: when one of them cannot be registered (its name is
    /// taken, it cannot say what it is), none is.
    pub fn load_library(&mut self, path: &Path) -> Result<Vec<String>, PluginError> {
        if !path.exists() {
            return Err(PluginError::Missing(path.to_owned()));
        }
        if is_python_module(path) {
            return self.load_python_module(path, &c_abi::python_bridge(path)?);
        }
        if let Some(plugin) = c_abi::open(path)? {
            return self.register_c_plugin(path, plugin);
        }
        let library = lib_header_from_path(path)
            .and_then(|header| header.init_root_module::<PluginLibraryRef>())
            .map_err(|e| library_error(path, e))?;
        let sources = library.sources().map(|f| f()).unwrap_or_default();
        self.register_exported(path, (library.deformers())(), sources)
    }

    /// Loads the Python module `module` through the Python bridge library `bridge`
    /// (`plugins/python`) and registers its deformers; returns their names. [`load_library`]
    /// does this for a `.py` file with the bridge it finds: named in `XFACE_PYTHON_BRIDGE`, or
    /// beside the running program.
    ///
    /// [`load_library`]: Registry::load_library
    pub fn load_python_module(
        &mut self,
        module: &Path,
        bridge: &Path,
    ) -> Result<Vec<String>, PluginError> {
        if !module.exists() {
            return Err(PluginError::Missing(module.to_owned()));
        }
        let plugin = c_abi::open_python(module, bridge)?;
        self.register_c_plugin(module, plugin)
    }

    /// Registers the deformers and sources of the C plugin (or Python module) at `path`, all
    /// or nothing.
    fn register_c_plugin(
        &mut self,
        path: &Path,
        plugin: c_abi::CPlugin,
    ) -> Result<Vec<String>, PluginError> {
        let deformers = plugin
            .deformers
            .into_iter()
            .map(|deformer| (deformer.info(), deformer))
            .collect();
        let sources = plugin
            .sources
            .into_iter()
            .map(|factory| (factory.info(), factory))
            .collect();
        self.register_all(path, deformers, sources)
    }

    /// Registers what a library exported, all or nothing.
    fn register_exported(
        &mut self,
        path: &Path,
        exported_deformers: RVec<FfiDeformerBox>,
        exported_sources: RVec<FfiSourceFactoryBox>,
    ) -> Result<Vec<String>, PluginError> {
        let broken = |reason: String| PluginError::Broken {
            path: path.to_owned(),
            reason,
        };
        let mut deformers = Vec::new();
        for exported in exported_deformers {
            let deformer = DynamicDeformer::new(exported).map_err(|e| broken(e.to_string()))?;
            let info = deformer.info();
            deformers.push((info, Arc::new(deformer) as Arc<dyn Deformer>));
        }
        let mut sources = Vec::new();
        for exported in exported_sources {
            let factory = DynamicSourceFactory::new(exported).map_err(|e| broken(e.to_string()))?;
            let info = factory.info();
            sources.push((info, Arc::new(factory) as Arc<dyn SourceFactory>));
        }
        self.register_all(path, deformers, sources)
    }

    /// Registers the deformers and sources of the library at `path`, all or nothing.
    fn register_all(
        &mut self,
        path: &Path,
        exported_deformers: Vec<(PluginInfo, Arc<dyn Deformer>)>,
        exported_sources: Vec<(PluginInfo, Arc<dyn SourceFactory>)>,
    ) -> Result<Vec<String>, PluginError> {
        let origin = Origin::Library(path.to_owned());
        let mut deformers = Vec::new();
        for (info, deformer) in exported_deformers {
            let entry = DeformerEntry {
                info,
                deformer,
                origin: origin.clone(),
            };
            self.check_deformer(&entry.info.name, &origin, &deformers)?;
            deformers.push(entry);
        }
        let mut sources = Vec::new();
        for (info, factory) in exported_sources {
            let entry = SourceEntry {
                info,
                factory,
                origin: origin.clone(),
            };
            self.check_source(&entry.info.name, &origin, &sources)?;
            sources.push(entry);
        }
        let names = deformers
            .iter()
            .map(|e| e.info.name.clone())
            .chain(sources.iter().map(|e| e.info.name.clone()))
            .collect();
        self.deformers.extend(deformers);
        self.sources.extend(sources);
        Ok(names)
    }

    /// Loads every library in the folders of `XFACE_PLUGIN_PATH`; returns the failures (a bad
    /// library does not stop the others).
    pub(crate) fn load_plugin_path(&mut self) -> Vec<PluginError> {
        let Some(value) = std::env::var_os(PLUGIN_PATH_VARIABLE) else {
            return Vec::new();
        };
        let mut errors = Vec::new();
        for folder in std::env::split_paths(&value).filter(|f| !f.as_os_str().is_empty()) {
            let Ok(listing) = std::fs::read_dir(&folder) else {
                errors.push(PluginError::Other {
                    path: folder.clone(),
                    reason: format!("{PLUGIN_PATH_VARIABLE} names a folder that cannot be read"),
                });
                continue;
            };
            let mut libraries: Vec<PathBuf> = listing
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| is_plugin_file(p))
                .collect();
            libraries.sort();
            errors.extend(
                libraries
                    .iter()
                    .filter_map(|library| self.load_library(library).err()),
            );
        }
        errors
    }
}

/// A Python module, for the Python bridge.
fn is_python_module(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()) == Some("py")
}

/// A file of a plugin folder to load: a dynamic library, or a Python module whose name does not
/// begin with `_` (Python's mark of a private module: a plugin's helpers).
fn is_plugin_file(path: &Path) -> bool {
    let private = path
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('_'));
    path.extension().and_then(|e| e.to_str()) == Some(std::env::consts::DLL_EXTENSION)
        || (is_python_module(path) && !private)
}

/// What the registry keeps of a deformer or a source alike.
trait Registered {
    fn info(&self) -> &PluginInfo;
    fn origin(&self) -> &Origin;
}

impl Registered for DeformerEntry {
    fn info(&self) -> &PluginInfo {
        &self.info
    }

    fn origin(&self) -> &Origin {
        &self.origin
    }
}

impl Registered for SourceEntry {
    fn info(&self) -> &PluginInfo {
        &self.info
    }

    fn origin(&self) -> &Origin {
        &self.origin
    }
}

/// The entry named `name`, or the error listing the known ones.
fn find<'a, E: Registered>(
    entries: &'a [E],
    kind: &'static str,
    name: &str,
) -> Result<&'a E, UnknownName> {
    entries
        .iter()
        .find(|e| e.info().name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = entries.iter().map(|e| e.info().name.as_str()).collect();
            unknown(kind, name, &names)
        })
}

/// Fails when `name` is among `existing`.
fn unique<'a, E: Registered + 'a>(
    mut existing: impl Iterator<Item = &'a E>,
    kind: &'static str,
    name: &str,
    origin: &Origin,
) -> Result<(), PluginError> {
    match existing.find(|e| e.info().name == name) {
        Some(first) => Err(duplicate(kind, name, origin, first.origin())),
        None => Ok(()),
    }
}

/// The error for a second registration of `name`.
fn duplicate(kind: &'static str, name: &str, origin: &Origin, first: &Origin) -> PluginError {
    PluginError::Duplicate {
        kind,
        path: origin.path(),
        name: name.to_owned(),
        existing: first.clone(),
    }
}

impl Origin {
    /// The library, or `<built-in>`, for messages.
    fn path(&self) -> PathBuf {
        match self {
            Origin::Library(path) => path.clone(),
            Origin::BuiltIn => PathBuf::from("<built-in>"),
            Origin::Program(what) => PathBuf::from(format!("<{what}>")),
        }
    }
}

/// The error for a name not registered, with a close one and the known ones.
fn unknown(kind: &'static str, name: &str, names: &[&str]) -> UnknownName {
    UnknownName {
        kind,
        name: name.to_owned(),
        suggestion: nearest(name, names).map(str::to_owned),
        known: names.iter().map(|n| (*n).to_owned()).collect(),
    }
}

fn library_error(path: &Path, error: LibraryError) -> PluginError {
    let path = path.to_owned();
    match error {
        LibraryError::OpenError { err, .. } => PluginError::NotALibrary {
            path,
            reason: err.to_string(),
        },
        LibraryError::GetSymbolError { .. } => PluginError::NotAPlugin(path),
        LibraryError::IncompatibleVersionNumber { actual_version, .. } => {
            PluginError::WrongVersion {
                path,
                plugin: actual_version.to_string(),
                host: PLUGIN_ABI_VERSION.to_owned(),
            }
        }
        LibraryError::AbiInstability(reason) => PluginError::WrongLayout {
            path,
            reason: reason.to_string(),
        },
        other => PluginError::Other {
            path,
            reason: other.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_are_registered_once() {
        let mut registry = Registry::with_builtins();
        let names: Vec<&str> = registry
            .deformers()
            .iter()
            .map(|e| e.info.name.as_str())
            .collect();
        assert_eq!(names, ["raised-cosine", "rbf", "ffd"]);
        let err = registry
            .register_deformer(
                Arc::new(xface_rbf::Rbf),
                Origin::Library("librbf.so".into()),
            )
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "plugin librbf.so: deformer `rbf` is already provided by built-in; a name can be registered once"
        );
    }

    /// A deformer that does nothing, of any name; `info` panics for the name `broken`.
    struct Named(&'static str);

    impl Deformer for Named {
        fn info(&self) -> PluginInfo {
            assert_ne!(self.0, "broken", "cannot say");
            PluginInfo::new(self.0, "1.0.0", "nothing")
        }

        fn bind(
            &self,
            region: &xface_plugin_api::Region,
            _: Option<&str>,
        ) -> Result<Box<dyn xface_plugin_api::BoundDeformer>, xface_plugin_api::DeformerError>
        {
            let weights = xface_plugin_api::SparseWeights::from_rows(
                region.influences.len(),
                region.vertices.iter().map(|_| Vec::new()),
            );
            Ok(Box::new(xface_plugin_api::LinearDeformer(weights)))
        }
    }

    fn exported(names: &[&'static str]) -> RVec<FfiDeformerBox> {
        names
            .iter()
            .map(|n| xface_plugin_api::ffi::to_ffi(Named(n)))
            .collect()
    }

    #[test]
    fn a_library_registers_all_its_plugins_or_none() {
        let mut registry = Registry::with_builtins();
        let path = Path::new("libboth.so");
        let err = registry
            .register_exported(path, exported(&["smooth", "rbf"]), RVec::new())
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "plugin libboth.so: deformer `rbf` is already provided by built-in; a name can be registered once"
        );
        assert!(
            registry.deformer("smooth").is_err(),
            "the library's first deformer is not left registered"
        );
        let err = registry
            .register_exported(path, exported(&["twice", "twice"]), RVec::new())
            .unwrap_err();
        assert!(matches!(err, PluginError::Duplicate { .. }), "{err}");
        assert!(registry.deformer("twice").is_err());
        let names = registry
            .register_exported(path, exported(&["smooth", "sharp"]), RVec::new())
            .unwrap();
        assert_eq!(names, ["smooth", "sharp"]);
        assert_eq!(registry.deformers().len(), 5);
    }

    #[test]
    fn a_plugin_that_panics_saying_what_it_is_is_refused() {
        let mut registry = Registry::empty();
        let err = registry
            .register_exported(
                Path::new("libbroken.so"),
                exported(&["fine", "broken"]),
                RVec::new(),
            )
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "plugin libbroken.so: deformer failed: info panicked: assertion `left != right` failed: cannot say\n  left: \"broken\"\n right: \"broken\""
        );
        assert!(registry.deformers().is_empty());
    }

    #[test]
    fn unknown_names_list_the_known_ones() {
        let err = Registry::with_builtins()
            .deformer("raised-cosin")
            .err()
            .unwrap();
        assert_eq!(
            err.to_string(),
            "unknown deformer `raised-cosin` (did you mean `raised-cosine`?); known deformers: raised-cosine, rbf, ffd"
        );
    }

    #[test]
    fn missing_and_non_library_files_are_clear_errors() {
        let mut registry = Registry::empty();
        let err = registry
            .load_library(Path::new("/nonexistent/libnothing.so"))
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "plugin /nonexistent/libnothing.so: no such file"
        );
        let dir = tempfile::tempdir().unwrap();
        let fake = dir.path().join("libfake.so");
        std::fs::write(&fake, "this is not a library").unwrap();
        let err = registry.load_library(&fake).unwrap_err().to_string();
        assert!(
            err.starts_with(&format!(
                "plugin {}: not a loadable library: ",
                fake.display()
            )),
            "{err}"
        );
    }
}
