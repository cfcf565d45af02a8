//! Agent profiles: the [`Profile`] format, where a profile named in a scene is looked up
//! (beside the scene, `../agents`, `IPGSIM_AGENTS_PATH`, the built-ins), and its checks.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::file::{LimitsPatch, PerceptionPatch, default_goal_tolerance, default_radius};
use super::resolve::Resolver;
use super::{SceneError, yaml};
use crate::builtin;
use crate::dynamics::{Dynamics, Limits};
use crate::planner::PlannerConfig;

/// An agent profile (a file in `agents/`): a planner plus body and limits.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Free text describing the profile.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Body radius (m). Default 0.35.
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Motion model. Default `unicycle`.
    #[serde(default)]
    pub dynamics: Dynamics,
    /// Changes single limits of the defaults ([`Limits::default`]); agents may change
    /// them further.
    #[serde(default)]
    pub limits: LimitsPatch,
    /// Goal distance tolerance (m). Default 0.2.
    #[serde(default = "default_goal_tolerance")]
    pub goal_tolerance: f64,
    /// Changes single fields of the scene's default perception.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionPatch>,
    /// The planner (`{type: NAME, ...}`), used unless the agent gives its own.
    #[serde(deserialize_with = "crate::scene::planner_field::planner")]
    pub planner: Arc<dyn PlannerConfig>,
    /// Ranges drawn per agent when scenes are sampled (`ipgsim sample`, `ipgsim eval`);
    /// ignored by scenes that name the profile directly.
    #[serde(default, skip_serializing_if = "ProfileRandomize::is_empty")]
    pub randomize: ProfileRandomize,
}

/// Uniform ranges `[low, high]` of body parameters, drawn per sampled agent and written
/// into the concrete scene (the planner's own `randomize` covers planner parameters).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileRandomize {
    /// Body radius (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<[f64; 2]>,
    /// Largest forward speed (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_max: Option<[f64; 2]>,
    /// Largest acceleration (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max: Option<[f64; 2]>,
    /// Largest turn rate (rad/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub w_max: Option<[f64; 2]>,
}

impl Profile {
    /// The profile as YAML (a file `profile: PATH` can name); reading it back gives the
    /// same profile.
    pub fn to_yaml(&self) -> Result<String, SceneError> {
        yaml::to_string(self).map_err(|message| {
            SceneError::unlocated(
                "profile",
                "",
                format!("cannot write the profile as YAML: {message}"),
            )
        })
    }
}

impl ProfileRandomize {
    /// True when no range is given.
    pub fn is_empty(&self) -> bool {
        self.fields().iter().all(|(_, r)| r.is_none())
    }
    /// `(field name, range)` in a fixed order (the order values are drawn in).
    pub fn fields(&self) -> [(&'static str, Option<[f64; 2]>); 4] {
        [
            ("radius", self.radius),
            ("v_max", self.v_max),
            ("a_max", self.a_max),
            ("w_max", self.w_max),
        ]
    }
}

/// The entry of `known` nearest to `word` in edits, if at most two edits away (a typo).
pub(crate) fn closest<'a>(word: &str, known: &'a [String]) -> Option<&'a str> {
    fn edits(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut prev = row[0];
            row[0] = i + 1;
            for (j, cb) in b.iter().enumerate() {
                let here = row[j + 1];
                row[j + 1] = (prev + usize::from(ca != *cb))
                    .min(row[j] + 1)
                    .min(here + 1);
                prev = here;
            }
        }
        row[b.len()]
    }
    known
        .iter()
        .map(|k| (edits(word, k), k))
        .filter(|(d, k)| *d <= 2 && *d < k.len())
        .min()
        .map(|(_, k)| k.as_str())
}

impl Resolver<'_> {
    /// Finds, parses and checks a profile (cached per scene).
    pub(super) fn profile(&mut self, path: &str, name: &str) -> Result<Profile, SceneError> {
        if let Some((p, _, _)) = self.profiles.get(name) {
            return Ok(p.clone());
        }
        let (text, src) = self
            .find_profile(name)?
            .ok_or_else(|| self.err(path, self.no_profile_message(name)))?;
        let parsed = yaml::parse::<Profile>(&src, &text)?;
        let p = parsed.value;
        let perr = |field: &str, msg: String| {
            SceneError::located(src.clone(), parsed.spans.locate(field), field, msg)
        };
        if !(p.radius > 0.0) {
            return Err(perr("radius", format!("must be > 0 (got {})", p.radius)));
        }
        if !(p.goal_tolerance > 0.0) {
            return Err(perr(
                "goal_tolerance",
                format!("must be > 0 (got {})", p.goal_tolerance),
            ));
        }
        // Checked here, so that an error points into the profile (the merged perception
        // is checked again at the agent).
        if let Some(per) = &p.perception {
            if let Some(r) = per.range
                && !(r > 0.0)
            {
                return Err(perr("perception.range", format!("must be > 0 (got {r})")));
            }
            if let Some(b) = per.behind_radius
                && !(b >= 0.0)
            {
                return Err(perr(
                    "perception.behind_radius",
                    format!("must be >= 0 (got {b})"),
                ));
            }
        }
        let mut l = Limits::default();
        p.limits.apply(&mut l);
        if let Err((field, e)) = l.validate() {
            return Err(perr(&format!("limits.{field}"), e.to_string()));
        }
        for (field, range) in p.randomize.fields() {
            if let Some([lo, hi]) = range
                && !(lo > 0.0 && lo <= hi)
            {
                return Err(perr(
                    &format!("randomize.{field}"),
                    format!("must be [low, high] with 0 < low <= high (got [{lo}, {hi}])"),
                ));
            }
        }
        self.profiles
            .insert(name.to_string(), (p.clone(), src, parsed.spans));
        Ok(p)
    }

    /// Why profile `name` was not found: where it was looked for, the built-ins, and the
    /// closest known name when one is near.
    pub(super) fn no_profile_message(&self, name: &str) -> String {
        let dirs = self.profile_dirs();
        let looked = if dirs.is_empty() {
            "no profile folders: the scene is not a file and IPGSIM_AGENTS_PATH is unset"
                .to_string()
        } else {
            format!(
                "looked in {}",
                dirs.iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        let mut known: Vec<String> = builtin::profile_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        for d in &dirs {
            if let Ok(entries) = std::fs::read_dir(d) {
                known.extend(entries.filter_map(|e| {
                    let p = e.ok()?.path();
                    (p.extension()? == "yaml").then(|| p.file_stem()?.to_str().map(String::from))?
                }));
            }
        }
        let hint = closest(name, &known)
            .map(|k| format!("; did you mean `{k}`?"))
            .unwrap_or_default();
        format!(
            "no agent profile `{name}` ({looked}); built-in profiles: {}{hint}",
            builtin::profile_names().join(", ")
        )
    }

    pub(super) fn profile_dirs(&self) -> Vec<PathBuf> {
        let mut dirs = Vec::new();
        if let Some(d) = self.dir {
            dirs.push(d.join("agents"));
            dirs.push(d.join("..").join("agents"));
        }
        if let Some(var) = std::env::var_os("IPGSIM_AGENTS_PATH") {
            dirs.extend(std::env::split_paths(&var));
        }
        dirs
    }

    /// The text of profile `name` and where it came from: a path (`.yaml` or with a `/`)
    /// as given, else the first profile folder holding `NAME.yaml`, else the built-in.
    /// `Ok(None)` when there is none; an error at the file when one exists but cannot be
    /// read (never silently the built-in of the same name instead).
    pub(super) fn find_profile(&self, name: &str) -> Result<Option<(String, String)>, SceneError> {
        if let Some(found) = self.pinned.get(name) {
            return Ok(Some(found.clone()));
        }
        let looks_like_path = name.ends_with(".yaml") || name.contains('/');
        if looks_like_path {
            let p = match self.dir {
                Some(d) if Path::new(name).is_relative() => d.join(name),
                _ => PathBuf::from(name),
            };
            return Ok(read_text(&p)?.map(|t| (t, p.display().to_string())));
        }
        for d in self.profile_dirs() {
            let p = d.join(format!("{name}.yaml"));
            if let Some(t) = read_text(&p)? {
                return Ok(Some((t, p.display().to_string())));
            }
        }
        Ok(builtin::profile(name).map(|t| (t.to_string(), format!("builtin:agents/{name}"))))
    }
}

/// The text of the file at `p`: `Ok(None)` when there is no such file; an error when it
/// exists but cannot be used (unreadable, a folder, not UTF-8: then at the line and
/// column of the first byte that is not).
pub(crate) fn read_text(p: &Path) -> Result<Option<String>, SceneError> {
    let file = p.display().to_string();
    match std::fs::read(p) {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(t) => Ok(Some(t)),
            Err(e) => {
                let bytes = e.as_bytes();
                let at = e.utf8_error().valid_up_to();
                let before = &bytes[..at];
                let line = before.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
                let start = before
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |k| k + 1);
                let column = String::from_utf8_lossy(&before[start..]).chars().count() as u64 + 1;
                let message = format!(
                    "not UTF-8 text (byte 0x{:02x}); save the file as UTF-8",
                    bytes[at]
                );
                Err(SceneError::located(file, Some((line, column)), "", message))
            }
        },
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(SceneError::unlocated(file, "", format!("cannot read: {e}"))),
    }
}
