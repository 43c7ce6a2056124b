//! Running the `rupture` binary from the integration tests.

use std::process::{Command, Output};

/// Run `rupture ARGS` with no inherited log filter or Slurm array variables.
pub fn rupture(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rupture"))
        .args(args)
        .env_remove("RUST_LOG")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .output()
        .expect("the rupture binary runs")
}

/// Standard output followed by standard error, for assertions and failure messages.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A fresh scratch directory `<temp>/rupture-<prefix>-<pid>-<tag>`, removed on drop unless the test is failing (kept for inspection).
pub struct Scratch(std::path::PathBuf);

impl Scratch {
    /// Create it empty (removing what an earlier run with the same pid left).
    pub fn new(prefix: &str, tag: &str) -> Self {
        let d = std::env::temp_dir().join(format!("rupture-{prefix}-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
}

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
