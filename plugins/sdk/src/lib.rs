//! Write ipgsim planners as dynamic libraries.
//!
//! Rust has no stable ABI, so a plugin and ipgsim talk through the small C ABI defined
//! here (and in `include/ipgsim_plugin.h` for plugins written in C):
//!
//! - the library exports `ipgsim_plugin_abi_version() -> u32`, read before anything else
//!   (it must equal [`ABI_VERSION`]), and `ipgsim_plugin_vtable() -> *const PluginVtable`;
//! - the [`PluginVtable`] carries the plugin's name and version, the sizes of the ABI
//!   structs it was compiled with ([`Layout`]), and the entry points: `manifest` (JSON:
//!   each planner type with a description and a JSON schema of its config), `create`
//!   (type name + config JSON -> handle, or error text), `plan` (handle + [`Observation`]
//!   -> [`Control`] and an optional trajectory, or error text), `destroy`, `free_string`.
//!
//! A Rust plugin implements [`Planner`] and lists its [`PlannerType`]s in
//! [`declare_plugin!`]; it writes no `unsafe` code, and every entry point catches panics
//! (a panic never crosses the boundary; a planner that panicked reports errors from then
//! on).
//!
//! Thread safety: ipgsim may call `plan` on different handles from different threads at
//! the same time, and may move a handle between threads, but one handle belongs to one
//! agent and is never used by two threads at once. `manifest` and `create` may be called
//! from any thread. Plugins must therefore not keep unsynchronised global state.
//!
//! Determinism: ipgsim's results are identical at any thread count as long as `plan`
//! depends only on the handle's own state and the observation.

#![warn(missing_docs)]

use std::ffi::{c_char, c_void};

/// The ABI version this SDK speaks. Bumped on any change of the structs or the vtable.
pub const ABI_VERSION: u32 = 1;
/// The exported symbol returning the ABI version (`uint32_t (*)(void)`).
pub const ABI_VERSION_SYMBOL: &str = "ipgsim_plugin_abi_version";
/// The exported symbol returning the vtable (`const IpgsimPluginVtable *(*)(void)`).
pub const VTABLE_SYMBOL: &str = "ipgsim_plugin_vtable";

/// [`Observation::dynamics`]: state `(x, y, theta, v)`, control `(a, w)`.
pub const DYNAMICS_UNICYCLE: u32 = 0;
/// [`Observation::dynamics`]: control is the new velocity `(vx, vy)`.
pub const DYNAMICS_HOLONOMIC: u32 = 1;
/// [`Control::kind`]: acceleration `a` (m/s^2) and turn rate `w` (rad/s).
pub const CONTROL_UNICYCLE: u32 = 0;
/// [`Control::kind`]: new velocity `vx`, `vy` (m/s).
pub const CONTROL_VELOCITY: u32 = 1;

/// Kinematic state: position (m), heading (rad), signed forward speed (m/s).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AgentState {
    /// x coordinate (m).
    pub x: f64,
    /// y coordinate (m).
    pub y: f64,
    /// Heading (rad, counter-clockwise from the x axis).
    pub theta: f64,
    /// Signed forward speed (m/s; negative when reversing).
    pub v: f64,
}

/// The ego's goal.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Goal {
    /// x coordinate of the goal (m).
    pub x: f64,
    /// y coordinate of the goal (m).
    pub y: f64,
    /// Reached within this distance (m).
    pub tolerance: f64,
    /// Goal heading (rad), meaningful only when `has_heading != 0`.
    pub heading: f64,
    /// Heading tolerance (rad).
    pub heading_tolerance: f64,
    /// Nonzero when the goal has a heading (`heading` is then meaningful).
    pub has_heading: u32,
    /// Padding; 0.
    pub reserved: u32,
}

/// Actuation limits (the simulator clamps controls to them anyway).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Limits {
    /// m/s; negative allows reversing (unicycle).
    pub v_min: f64,
    /// m/s.
    pub v_max: f64,
    /// m/s^2 (unicycle).
    pub a_max: f64,
    /// rad/s (unicycle).
    pub w_max: f64,
}

/// Another agent the ego sees.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObservedAgent {
    /// The agent's id (unique in the scene).
    pub id: u64,
    /// Its kinematic state.
    pub state: AgentState,
    /// Velocity, x component (m/s).
    pub vx: f64,
    /// Velocity, y component (m/s).
    pub vy: f64,
    /// Body radius (m).
    pub radius: f64,
    /// The ego's estimate of its goal, x coordinate (m).
    pub goal_x: f64,
    /// The ego's estimate of its goal, y coordinate (m).
    pub goal_y: f64,
    /// Nonzero once it stopped for good (reached its goal or was frozen).
    pub is_static: u32,
    /// Padding; 0.
    pub reserved: u32,
}

/// The nearest point of one obstacle (or one side of the boundary) to the ego's centre.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObstaclePoint {
    /// x coordinate of the nearest point on the obstacle's surface (m).
    pub x: f64,
    /// y coordinate of that point (m).
    pub y: f64,
    /// Signed distance from the ego's centre to that surface (m, negative inside).
    pub distance: f64,
}

/// What a planner gets each step. The arrays are valid only during the `plan` call.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Observation {
    /// Step index (0 = first decision).
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Step length (s).
    pub dt: f64,
    /// The ego's id.
    pub ego_id: u64,
    /// The ego's kinematic state.
    pub ego: AgentState,
    /// Ego velocity, x component (m/s).
    pub ego_vx: f64,
    /// Ego velocity, y component (m/s).
    pub ego_vy: f64,
    /// Ego body radius (m).
    pub radius: f64,
    /// [`DYNAMICS_UNICYCLE`] or [`DYNAMICS_HOLONOMIC`].
    pub dynamics: u32,
    /// Padding; 0.
    pub reserved: u32,
    /// The ego's goal.
    pub goal: Goal,
    /// The ego's actuation limits.
    pub limits: Limits,
    /// Visible agents, nearest first (`others_len` of them).
    pub others: *const ObservedAgent,
    /// Number of entries in `others`.
    pub others_len: usize,
    /// Every obstacle's nearest point, then the boundary's four sides, nearest first.
    pub obstacles: *const ObstaclePoint,
    /// Number of entries in `obstacles`.
    pub obstacles_len: usize,
}

/// A control. `kind` selects which fields are read.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Control {
    /// [`CONTROL_UNICYCLE`] or [`CONTROL_VELOCITY`].
    pub kind: u32,
    /// Padding; 0.
    pub reserved: u32,
    /// Acceleration (m/s^2), read when `kind` is [`CONTROL_UNICYCLE`].
    pub a: f64,
    /// Turn rate (rad/s), read when `kind` is [`CONTROL_UNICYCLE`].
    pub w: f64,
    /// New velocity, x component (m/s), read when `kind` is [`CONTROL_VELOCITY`].
    pub vx: f64,
    /// New velocity, y component (m/s), read when `kind` is [`CONTROL_VELOCITY`].
    pub vy: f64,
}

impl Control {
    /// Acceleration `a` (m/s^2) and turn rate `w` (rad/s).
    pub fn unicycle(a: f64, w: f64) -> Self {
        Self {
            kind: CONTROL_UNICYCLE,
            a,
            w,
            ..Self::default()
        }
    }
    /// The new velocity (m/s), for holonomic agents.
    pub fn velocity(vx: f64, vy: f64) -> Self {
        Self {
            kind: CONTROL_VELOCITY,
            vx,
            vy,
            ..Self::default()
        }
    }
}

/// Where `plan` writes its result. The host owns the trajectory buffer.
#[repr(C)]
#[derive(Debug)]
pub struct PlanOutput {
    /// The control to apply this step.
    pub control: Control,
    /// Room for `trajectory_capacity` states; the plugin sets `trajectory_len`.
    pub trajectory: *mut AgentState,
    /// Number of states the `trajectory` buffer has room for.
    pub trajectory_capacity: usize,
    /// Number of states the plugin wrote (at most `trajectory_capacity`).
    pub trajectory_len: usize,
}

/// The sizes (bytes) of the ABI structs a plugin was compiled with; the host refuses a
/// plugin whose sizes differ from its own.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// `size_of::<Observation>()`.
    pub observation: u32,
    /// `size_of::<AgentState>()`.
    pub agent_state: u32,
    /// `size_of::<Goal>()`.
    pub goal: u32,
    /// `size_of::<Limits>()`.
    pub limits: u32,
    /// `size_of::<ObservedAgent>()`.
    pub observed_agent: u32,
    /// `size_of::<ObstaclePoint>()`.
    pub obstacle_point: u32,
    /// `size_of::<Control>()`.
    pub control: u32,
    /// `size_of::<PlanOutput>()`.
    pub plan_output: u32,
}

impl Layout {
    /// The sizes in this build.
    pub const fn current() -> Self {
        use std::mem::size_of;
        Self {
            observation: size_of::<Observation>() as u32,
            agent_state: size_of::<AgentState>() as u32,
            goal: size_of::<Goal>() as u32,
            limits: size_of::<Limits>() as u32,
            observed_agent: size_of::<ObservedAgent>() as u32,
            obstacle_point: size_of::<ObstaclePoint>() as u32,
            control: size_of::<Control>() as u32,
            plan_output: size_of::<PlanOutput>() as u32,
        }
    }
    /// `(name, size)` pairs, for messages.
    pub fn fields(&self) -> [(&'static str, u32); 8] {
        [
            ("observation", self.observation),
            ("agent_state", self.agent_state),
            ("goal", self.goal),
            ("limits", self.limits),
            ("observed_agent", self.observed_agent),
            ("obstacle_point", self.obstacle_point),
            ("control", self.control),
            ("plan_output", self.plan_output),
        ]
    }
}

// The C header states the same sizes (for 64-bit targets).
#[cfg(target_pointer_width = "64")]
const _: () = {
    let l = Layout::current();
    assert!(l.agent_state == 32);
    assert!(l.goal == 48);
    assert!(l.limits == 32);
    assert!(l.observed_agent == 88);
    assert!(l.obstacle_point == 24);
    assert!(l.observation == 208);
    assert!(l.control == 40);
    assert!(l.plan_output == 64);
    assert!(std::mem::size_of::<PluginVtable>() == 96);
};

/// `manifest()`: JSON text, released with `free_string`.
pub type ManifestFn = unsafe extern "C" fn() -> *mut c_char;
/// `create(type_name, config_json, error_out)`: a handle, or null with `*error_out` set
/// to error text (released with `free_string`).
pub type CreateFn = unsafe extern "C" fn(
    type_name: *const c_char,
    config_json: *const c_char,
    error_out: *mut *mut c_char,
) -> *mut c_void;
/// `plan(handle, observation, output)`: null on success, else error text (released with
/// `free_string`).
pub type PlanFn = unsafe extern "C" fn(
    handle: *mut c_void,
    observation: *const Observation,
    output: *mut PlanOutput,
) -> *mut c_char;
/// `destroy(handle)`.
pub type DestroyFn = unsafe extern "C" fn(handle: *mut c_void);
/// `free_string(text)`: releases a string the plugin returned.
pub type FreeStringFn = unsafe extern "C" fn(text: *mut c_char);

/// What `ipgsim_plugin_vtable()` returns. It must stay valid for the life of the process.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PluginVtable {
    /// Must equal [`ABI_VERSION`].
    pub abi_version: u32,
    /// Padding; 0.
    pub reserved: u32,
    /// The struct sizes the plugin was compiled with ([`Layout::current`]).
    pub layout: Layout,
    /// NUL-terminated UTF-8, static.
    pub name: *const c_char,
    /// NUL-terminated UTF-8, static.
    pub version: *const c_char,
    /// See [`ManifestFn`].
    pub manifest: Option<ManifestFn>,
    /// See [`CreateFn`].
    pub create: Option<CreateFn>,
    /// See [`PlanFn`].
    pub plan: Option<PlanFn>,
    /// See [`DestroyFn`].
    pub destroy: Option<DestroyFn>,
    /// See [`FreeStringFn`].
    pub free_string: Option<FreeStringFn>,
}

// ---------------------------------------------------------------------------------------
// The safe side, for plugin authors.

/// One step's observation, with its arrays as slices.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// The raw observation (ego, goal, limits, time).
    pub raw: &'a Observation,
    /// Visible agents, nearest first.
    pub others: &'a [ObservedAgent],
    /// Nearest points of obstacles and boundary sides, nearest first.
    pub obstacles: &'a [ObstaclePoint],
}

impl std::ops::Deref for View<'_> {
    type Target = Observation;
    fn deref(&self) -> &Observation {
        self.raw
    }
}

/// What a planner decided.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Plan {
    /// The control to apply this step.
    pub control: Control,
    /// The planned trajectory (optional; the host keeps as many states as it has room
    /// for).
    pub trajectory: Vec<AgentState>,
}

impl From<Control> for Plan {
    fn from(control: Control) -> Self {
        Plan {
            control,
            trajectory: Vec::new(),
        }
    }
}

/// A planner for one agent. `Send`: the host may move it between threads (never shares
/// it).
pub trait Planner: Send {
    /// Decides this step's control; an `Err` text is shown to the user and the agent
    /// brakes for this step.
    fn plan(&mut self, obs: &View<'_>) -> Result<Plan, String>;
}

/// One planner type a plugin offers.
pub struct PlannerType {
    /// The name scenes use: `planner: {type: NAME, ...}`.
    pub name: &'static str,
    /// One line for `ipgsim plugins`.
    pub description: &'static str,
    /// A JSON schema of the config (the fields besides `type`).
    pub config_schema: fn() -> serde_json::Value,
    /// Makes a planner from the config JSON (an object, without `type`); an `Err` text is
    /// shown as the scene's error at the agent's `planner`.
    pub create: fn(config_json: &str) -> Result<Box<dyn Planner>, String>,
}

/// Parses a config object; the error text names the problem without JSON positions
/// (the host points at the scene file).
pub fn parse_config<C: serde::de::DeserializeOwned>(config_json: &str) -> Result<C, String> {
    serde_json::from_str(config_json).map_err(|e| {
        let text = e.to_string();
        match text.find(" at line ") {
            Some(k) => text[..k].to_string(),
            None => text,
        }
    })
}

/// Declares the plugin: its name, version and planner types. Use once per library.
///
/// ```ignore
/// ipgsim_plugin_sdk::declare_plugin! {
///     name: "my_plugin",
///     version: env!("CARGO_PKG_VERSION"),
///     planners: [my_planner_type()],
/// }
/// ```
#[macro_export]
macro_rules! declare_plugin {
    (name: $name:expr, version: $version:expr, planners: [$($planner:expr),* $(,)?] $(,)?) => {
        /// The ABI version this plugin was built for.
        #[unsafe(no_mangle)]
        pub extern "C" fn ipgsim_plugin_abi_version() -> u32 {
            $crate::ABI_VERSION
        }

        /// The plugin's vtable.
        #[unsafe(no_mangle)]
        pub extern "C" fn ipgsim_plugin_vtable() -> *const $crate::PluginVtable {
            fn definition() -> $crate::__private::PluginDef {
                $crate::__private::PluginDef {
                    name: $name,
                    version: $version,
                    planners: vec![$($planner),*],
                }
            }
            $crate::__private::vtable(definition)
        }
    };
}

#[doc(hidden)]
pub mod __private;
