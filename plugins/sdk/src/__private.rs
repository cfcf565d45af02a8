//! The runtime behind [`declare_plugin!`](crate::declare_plugin): the `extern "C"` entry
//! points, each wrapped in `catch_unwind`. Not for direct use.

use std::ffi::{CStr, CString, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;

use crate::{
    ABI_VERSION, Layout, Observation, PlanOutput, Planner, PlannerType, PluginVtable, View,
};

/// What `declare_plugin!` collects.
pub struct PluginDef {
    pub name: &'static str,
    pub version: &'static str,
    pub planners: Vec<PlannerType>,
}

struct Runtime {
    def: PluginDef,
    // Kept alive for the pointers in `vtable`.
    _name: CString,
    _version: CString,
    vtable: PluginVtable,
}

// SAFETY: the raw pointers in `vtable` point into `_name` and `_version`, which live
// (unchanged) as long as the runtime, i.e. for the life of the process; everything
// else is plain data and `fn` pointers.
unsafe impl Sync for Runtime {}
// SAFETY: as above; nothing in the runtime is tied to a thread.
unsafe impl Send for Runtime {}

static RUNTIME: OnceLock<Runtime> = OnceLock::new();

fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', "\\0")).unwrap_or_default()
}

fn text_out(text: &str) -> *mut c_char {
    c_string(text).into_raw()
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic payload".into())
}

/// Builds (once) and returns the vtable; null if building it panicked.
pub fn vtable(definition: fn() -> PluginDef) -> *const PluginVtable {
    let built = catch_unwind(|| {
        let rt = RUNTIME.get_or_init(|| {
            let def = definition();
            let name = c_string(def.name);
            let version = c_string(def.version);
            let vtable = PluginVtable {
                abi_version: ABI_VERSION,
                reserved: 0,
                layout: Layout::current(),
                name: name.as_ptr(),
                version: version.as_ptr(),
                manifest: Some(manifest),
                create: Some(create),
                plan: Some(plan),
                destroy: Some(destroy),
                free_string: Some(free_string),
            };
            Runtime {
                def,
                _name: name,
                _version: version,
                vtable,
            }
        });
        &rt.vtable as *const PluginVtable
    });
    built.unwrap_or(std::ptr::null())
}

fn manifest_json(def: &PluginDef) -> String {
    let planners: Vec<serde_json::Value> = def
        .planners
        .iter()
        .map(|p| {
            serde_json::json!({
                "type": p.name,
                "description": p.description,
                "config_schema": (p.config_schema)(),
            })
        })
        .collect();
    serde_json::json!({
        "name": def.name,
        "version": def.version,
        "planners": planners,
    })
    .to_string()
}

unsafe extern "C" fn manifest() -> *mut c_char {
    let r = catch_unwind(|| match RUNTIME.get() {
        Some(rt) => manifest_json(&rt.def),
        None => "{}".to_string(),
    });
    match r {
        Ok(json) => text_out(&json),
        Err(p) => text_out(&format!(
            "{{\"error\": {}}}",
            serde_json::Value::from(panic_text(&*p))
        )),
    }
}

/// One planner instance behind a handle.
struct Instance {
    planner: Box<dyn Planner>,
    /// Set when `plan` panicked: the planner's state is unknown from then on.
    poisoned: Option<String>,
}

/// Reads a C string argument.
///
/// # Safety
/// `p` is null or a valid NUL-terminated string.
unsafe fn arg<'a>(p: *const c_char, what: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{what} is null"));
    }
    // SAFETY: the caller promises a valid NUL-terminated string.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| format!("{what} is not UTF-8"))
}

unsafe extern "C" fn create(
    type_name: *const c_char,
    config_json: *const c_char,
    error_out: *mut *mut c_char,
) -> *mut c_void {
    let r = catch_unwind(AssertUnwindSafe(|| -> Result<Instance, String> {
        // SAFETY: the ABI says both are NUL-terminated strings.
        let ty = unsafe { arg(type_name, "type name") }?;
        // SAFETY: as above.
        let config = unsafe { arg(config_json, "config") }?;
        let rt = RUNTIME.get().ok_or("the plugin's vtable was not read")?;
        let p = rt
            .def
            .planners
            .iter()
            .find(|p| p.name == ty)
            .ok_or_else(|| format!("this plugin has no planner type `{ty}`"))?;
        let planner = (p.create)(config)?;
        Ok(Instance {
            planner,
            poisoned: None,
        })
    }));
    let err = match r {
        Ok(Ok(instance)) => return Box::into_raw(Box::new(instance)) as *mut c_void,
        Ok(Err(e)) => e,
        Err(p) => format!("create panicked: {}", panic_text(&*p)),
    };
    if !error_out.is_null() {
        // SAFETY: a non-null `error_out` points to a writable `char *` (the ABI).
        unsafe { *error_out = text_out(&err) };
    }
    std::ptr::null_mut()
}

unsafe extern "C" fn plan(
    handle: *mut c_void,
    observation: *const Observation,
    output: *mut PlanOutput,
) -> *mut c_char {
    if handle.is_null() || observation.is_null() || output.is_null() {
        return text_out("plan called with a null argument");
    }
    // SAFETY: a non-null handle came from `create` and is used by one thread at a time
    // (the ABI's contract), so this is the only reference to the instance.
    let instance = unsafe { &mut *(handle as *mut Instance) };
    if let Some(why) = &instance.poisoned {
        return text_out(&format!("the planner panicked earlier ({why})"));
    }
    // SAFETY: the host passes a valid observation, whose arrays hold `*_len` elements
    // for the duration of this call (the ABI's contract).
    let obs = unsafe { &*observation };
    let others = if obs.others_len == 0 || obs.others.is_null() {
        &[][..]
    } else {
        // SAFETY: as above.
        unsafe { std::slice::from_raw_parts(obs.others, obs.others_len) }
    };
    let obstacles = if obs.obstacles_len == 0 || obs.obstacles.is_null() {
        &[][..]
    } else {
        // SAFETY: as above.
        unsafe { std::slice::from_raw_parts(obs.obstacles, obs.obstacles_len) }
    };
    let view = View {
        raw: obs,
        others,
        obstacles,
    };
    let planner = &mut instance.planner;
    match catch_unwind(AssertUnwindSafe(|| planner.plan(&view))) {
        Ok(Ok(p)) => {
            // SAFETY: the host passes a valid, exclusive output whose trajectory buffer
            // has room for `trajectory_capacity` states.
            let out = unsafe { &mut *output };
            out.control = p.control;
            let n = if out.trajectory.is_null() {
                0
            } else {
                p.trajectory.len().min(out.trajectory_capacity)
            };
            if n > 0 {
                // SAFETY: as above; `n` is within the capacity.
                let buf = unsafe { std::slice::from_raw_parts_mut(out.trajectory, n) };
                buf.copy_from_slice(&p.trajectory[..n]);
            }
            out.trajectory_len = n;
            std::ptr::null_mut()
        }
        Ok(Err(e)) => text_out(&e),
        Err(payload) => {
            let why = panic_text(&*payload);
            instance.poisoned = Some(why.clone());
            text_out(&format!("plan panicked: {why}"))
        }
    }
}

unsafe extern "C" fn destroy(handle: *mut c_void) {
    if handle.is_null() {
        return;
    }
    // SAFETY: the handle came from `create` and is destroyed once (the ABI's contract).
    let instance = unsafe { Box::from_raw(handle as *mut Instance) };
    // A panicking Drop must not cross the boundary either.
    let _ = catch_unwind(AssertUnwindSafe(move || drop(instance)));
}

unsafe extern "C" fn free_string(text: *mut c_char) {
    if !text.is_null() {
        // SAFETY: every string this plugin hands out comes from `CString::into_raw`.
        drop(unsafe { CString::from_raw(text) });
    }
}
