//! [`SceneError`]: what is wrong with a scene, and where (file, line, column, field path).

/// A scene that cannot be used, and where. When a scene has several independent mistakes
/// (in different obstacles, zones or agents), the first is this error and the others are
/// in [`SceneError::more`]; `Display` shows them all, one per line.
#[derive(Clone, PartialEq, thiserror::Error)]
pub struct SceneError {
    /// The file (or `builtin:NAME`).
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<u64>,
    /// 1-based column, when known.
    pub column: Option<u64>,
    /// Field path, e.g. `agents[1].limits.v_min` (empty for the whole document).
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
    /// Further independent errors of the same scene, in file order (boxed: keeps the error
    /// small for `Result`s on the happy path).
    pub more: Box<[SceneError]>,
}

impl SceneError {
    /// An error at `path` of `file` (a file, `builtin:NAME`, or a command-line option) whose
    /// line and column are unknown.
    pub fn unlocated(
        file: impl Into<String>,
        path: impl Into<String>,
        message: impl Into<String>,
    ) -> SceneError {
        Self::located(file, None, path, message)
    }

    /// An error at `path` of `file`, at `(line, column)` when known.
    pub fn located(
        file: impl Into<String>,
        at: Option<(u64, u64)>,
        path: impl Into<String>,
        message: impl Into<String>,
    ) -> SceneError {
        SceneError {
            file: file.into(),
            line: at.map(|a| a.0),
            column: at.map(|a| a.1),
            path: path.into(),
            message: message.into(),
            more: Box::default(),
        }
    }

    /// The first error of `errors` with the others as [`SceneError::more`]; `None` when
    /// there is none.
    pub fn collect(errors: Vec<SceneError>) -> Option<SceneError> {
        let mut it = errors.into_iter();
        let mut first = it.next()?;
        let mut more = std::mem::take(&mut first.more).into_vec();
        // The same mistake met twice (one profile used by two agents) is reported once.
        let key = |k: &SceneError| {
            (
                k.file.clone(),
                k.line,
                k.column,
                k.path.clone(),
                k.message.clone(),
            )
        };
        let mut seen: std::collections::HashSet<_> =
            std::iter::once(&first).chain(&more).map(key).collect();
        for e in it {
            if seen.insert(key(&e)) {
                more.push(e);
            }
        }
        first.more = more.into_boxed_slice();
        Some(first)
    }

    /// This error and the further ones, in order.
    pub fn all(&self) -> impl Iterator<Item = &SceneError> {
        std::iter::once(self).chain(self.more.iter())
    }
}

/// Shows the `Display` text, so that `main` returning a `SceneError` prints the location
/// and message rather than the struct.
impl std::fmt::Debug for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(self, f)
    }
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        if !self.path.is_empty() {
            write!(f, ": {}", self.path)?;
        }
        write!(f, ": {}", self.message)?;
        // Enough to fix a batch; the rest are in `more`.
        const SHOWN: usize = 9;
        for e in self.more.iter().take(SHOWN) {
            write!(f, "\n{e}")?;
        }
        if self.more.len() > SHOWN {
            write!(f, "\n... and {} more errors", self.more.len() - SHOWN)?;
        }
        Ok(())
    }
}
