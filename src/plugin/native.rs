//! The only `unsafe` code in ipgsim: opening plugin libraries (libloading) and calling
//! their C ABI. Every block says why it is sound; the rest of the plugin module is safe
//! code built on the three things here: [`open`], [`Fns::create`] and
//! [`NativeHandle::plan`].
#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char, c_void};
use std::path::Path;
use std::ptr::NonNull;

use ipgsim_plugin_sdk as sdk;
use libloading::Library;

use super::PluginError;

/// The entry points of one loaded plugin (plain `fn` pointers: `Send + Sync`).
#[derive(Clone, Copy)]
pub(super) struct Fns {
    create: sdk::CreateFn,
    plan: sdk::PlanFn,
    destroy: sdk::DestroyFn,
    free_string: sdk::FreeStringFn,
}

impl std::fmt::Debug for Fns {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Fns")
    }
}

/// What [`open`] read from a library.
pub(super) struct Opened {
    pub name: String,
    pub version: String,
    pub manifest: String,
    pub fns: Fns,
}

/// Reads a static string the plugin points at.
fn static_text(p: *const c_char, what: &str, path: &str) -> Result<String, PluginError> {
    if p.is_null() {
        return Err(PluginError::BadVtable {
            path: path.into(),
            message: format!("{what} is null"),
        });
    }
    // SAFETY: the ABI says `name` and `version` are static NUL-terminated strings; a
    // plugin is trusted to keep that promise (it is native code run in-process anyway).
    let text = unsafe { CStr::from_ptr(p) };
    text.to_str()
        .map(str::to_string)
        .map_err(|_| PluginError::BadVtable {
            path: path.into(),
            message: format!("{what} is not UTF-8"),
        })
}

/// Opens a plugin: loads the library (never to be unloaded), checks the ABI version,
/// then the vtable's version and struct sizes, and reads its name, version and manifest.
pub(super) fn open(path: &Path) -> Result<Opened, PluginError> {
    let shown = path.display().to_string();
    if let Some(message) = super::image::truncated_elf(path) {
        return Err(PluginError::Open {
            path: shown,
            message,
        });
    }
    // SAFETY: loading a library runs its initialisers. Plugins are trusted native code
    // by contract (the user names them; README: load only what you built).
    let lib = unsafe { Library::new(path) }.map_err(|e| PluginError::Open {
        path: shown.clone(),
        message: e.to_string(),
    })?;
    // Never unloaded: handles, strings and function pointers stay valid forever, and no
    // library code can run after its image is gone.
    let lib: &'static Library = Box::leak(Box::new(lib));
    let symbol = |name: &'static str| PluginError::NotAPlugin {
        path: shown.clone(),
        symbol: name,
    };

    // SAFETY: the symbol's type is fixed by the ABI (`uint32_t (*)(void)`), in every
    // version of it; this is the first and only thing read before the version matches.
    let abi_version: sdk_abi_fn = *unsafe { lib.get::<sdk_abi_fn>(b"ipgsim_plugin_abi_version\0") }
        .map_err(|_| symbol(sdk::ABI_VERSION_SYMBOL))?;
    // SAFETY: a function of no arguments returning a number, per the ABI.
    let found = unsafe { abi_version() };
    if found != sdk::ABI_VERSION {
        return Err(PluginError::AbiMismatch {
            path: shown,
            found,
            expected: sdk::ABI_VERSION,
        });
    }
    // SAFETY: the type is the one this ABI version defines for the symbol.
    let vtable_fn: sdk_vtable_fn = *unsafe { lib.get::<sdk_vtable_fn>(b"ipgsim_plugin_vtable\0") }
        .map_err(|_| symbol(sdk::VTABLE_SYMBOL))?;
    // SAFETY: a function of no arguments returning a pointer, per the ABI.
    let ptr = unsafe { vtable_fn() };
    if ptr.is_null() {
        return Err(PluginError::BadVtable {
            path: shown,
            message: "ipgsim_plugin_vtable returned null".into(),
        });
    }
    // SAFETY: non-null, and with the ABI version checked it points at a `PluginVtable`
    // that stays valid for the life of the process. Copied out (unaligned-safe) so no
    // reference into plugin memory is kept.
    let vt: sdk::PluginVtable = unsafe { ptr.read_unaligned() };
    if vt.abi_version != sdk::ABI_VERSION {
        return Err(PluginError::AbiMismatch {
            path: shown,
            found: vt.abi_version,
            expected: sdk::ABI_VERSION,
        });
    }
    let ours = sdk::Layout::current();
    for ((what, theirs), (_, mine)) in vt.layout.fields().into_iter().zip(ours.fields()) {
        if theirs != mine {
            return Err(PluginError::Layout {
                path: shown,
                what,
                found: theirs,
                expected: mine,
            });
        }
    }
    let missing = |what: &str| PluginError::BadVtable {
        path: shown.clone(),
        message: format!("the vtable's `{what}` is null"),
    };
    let manifest = vt.manifest.ok_or_else(|| missing("manifest"))?;
    let fns = Fns {
        create: vt.create.ok_or_else(|| missing("create"))?,
        plan: vt.plan.ok_or_else(|| missing("plan"))?,
        destroy: vt.destroy.ok_or_else(|| missing("destroy"))?,
        free_string: vt.free_string.ok_or_else(|| missing("free_string"))?,
    };
    let name = static_text(vt.name, "name", &shown)?;
    let version = static_text(vt.version, "version", &shown)?;
    // SAFETY: `manifest` takes no arguments and returns a string to free (the ABI).
    let text = unsafe { manifest() };
    let manifest = fns.take_text(text).ok_or_else(|| PluginError::BadVtable {
        path: shown.clone(),
        message: "manifest() returned null".into(),
    })?;
    Ok(Opened {
        name,
        version,
        manifest,
        fns,
    })
}

#[allow(non_camel_case_types)]
type sdk_abi_fn = unsafe extern "C" fn() -> u32;
#[allow(non_camel_case_types)]
type sdk_vtable_fn = unsafe extern "C" fn() -> *const sdk::PluginVtable;

impl Fns {
    /// Copies and releases a string the plugin returned (None for null).
    fn take_text(&self, p: *mut c_char) -> Option<String> {
        if p.is_null() {
            return None;
        }
        // SAFETY: a non-null string from the plugin is NUL-terminated and ours to
        // release once with its own `free_string` (the ABI); it is not used afterwards.
        let text = unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
        // SAFETY: as above.
        unsafe { (self.free_string)(p) };
        Some(text)
    }

    /// Makes a planner instance of `type_name` from its config JSON, or the plugin's
    /// error text.
    pub(super) fn create(
        &self,
        type_name: &str,
        config_json: &str,
    ) -> Result<NativeHandle, String> {
        let ty = CString::new(type_name).map_err(|_| "type name contains NUL".to_string())?;
        let cfg = CString::new(config_json).map_err(|_| "config contains NUL".to_string())?;
        let mut error: *mut c_char = std::ptr::null_mut();
        // SAFETY: both strings are NUL-terminated and outlive the call; `error` is a
        // valid place for the plugin to store an error string.
        let handle = unsafe { (self.create)(ty.as_ptr(), cfg.as_ptr(), &mut error) };
        let text = self.take_text(error);
        match NonNull::new(handle) {
            Some(ptr) => Ok(NativeHandle { ptr, fns: *self }),
            None => Err(text.unwrap_or_else(|| "create failed without a message".into())),
        }
    }
}

/// One planner instance inside a plugin; destroyed on drop.
pub(super) struct NativeHandle {
    ptr: NonNull<c_void>,
    fns: Fns,
}

// SAFETY: the ABI requires a handle to be movable between threads; it is used by one
// thread at a time, which `&mut self` in `plan` guarantees (the type is not `Sync`).
unsafe impl Send for NativeHandle {}

impl std::fmt::Debug for NativeHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "NativeHandle({:p})", self.ptr)
    }
}

impl NativeHandle {
    /// Calls `plan` with `base` (its array pointers are replaced by `others` and
    /// `obstacles`); returns the control and how many states of `trajectory` it wrote.
    pub(super) fn plan(
        &mut self,
        base: &sdk::Observation,
        others: &[sdk::ObservedAgent],
        obstacles: &[sdk::ObstaclePoint],
        trajectory: &mut [sdk::AgentState],
    ) -> Result<(sdk::Control, usize), String> {
        let obs = sdk::Observation {
            others: others.as_ptr(),
            others_len: others.len(),
            obstacles: obstacles.as_ptr(),
            obstacles_len: obstacles.len(),
            ..*base
        };
        let mut out = sdk::PlanOutput {
            // An unknown kind: a plugin that writes no control is caught by the caller.
            control: sdk::Control {
                kind: u32::MAX,
                ..sdk::Control::default()
            },
            trajectory: trajectory.as_mut_ptr(),
            trajectory_capacity: trajectory.len(),
            trajectory_len: 0,
        };
        // SAFETY: the handle came from this plugin's `create` and is not destroyed;
        // `&mut self` makes this the only call on it; `obs` and the arrays it points to
        // live until the call returns; `out` is exclusive and its buffer holds
        // `trajectory_capacity` states.
        let error = unsafe { (self.fns.plan)(self.ptr.as_ptr(), &obs, &mut out) };
        if let Some(text) = self.fns.take_text(error) {
            return Err(text);
        }
        Ok((out.control, out.trajectory_len.min(trajectory.len())))
    }
}

impl Drop for NativeHandle {
    fn drop(&mut self) {
        // SAFETY: the handle came from `create` and is destroyed exactly once, here.
        unsafe { (self.fns.destroy)(self.ptr.as_ptr()) };
    }
}
