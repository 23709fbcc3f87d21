//! Stamps the git commit into the binary (HOOPSIM_GIT_COMMIT), for `hoopsim --version` and
//! the MCAP header (`hoopsim::version`). Outside a git checkout (a source tarball, a crate
//! download) or without `git` on the PATH the variable is empty and the version says
//! "commit unknown" instead of failing the build.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!text.is_empty()).then_some(text)
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=HOOPSIM_GIT_COMMIT");
    // A commit given from outside (e.g. a packager building from a tarball) wins.
    let commit = std::env::var("HOOPSIM_GIT_COMMIT")
        .ok()
        .filter(|c| !c.is_empty())
        .or_else(|| git(&["rev-parse", "HEAD"]))
        .unwrap_or_default();
    // Rebuild when HEAD moves: HEAD itself (branch switch) and the branch's ref (commit).
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
    }
    if let Some(common) = git(&["rev-parse", "--git-common-dir"]) {
        println!("cargo:rerun-if-changed={common}/packed-refs");
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            println!("cargo:rerun-if-changed={common}/{branch}");
        }
    }
    println!("cargo:rustc-env=HOOPSIM_GIT_COMMIT={commit}");
}
