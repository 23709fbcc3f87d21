//! The simulator's version and the git commit it was built from, one text for
//! `hoopsim --version` and the MCAP header and metadata of every recording, so a file
//! names the exact source that produced it.

/// The crate version, e.g. "0.1.0".
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The full git commit hash the binary was built from, None when it was built outside a
/// git checkout (see build.rs: the environment variable HOOPSIM_GIT_COMMIT can supply it).
pub fn git_commit() -> Option<&'static str> {
    let commit = env!("HOOPSIM_GIT_COMMIT");
    (!commit.is_empty()).then_some(commit)
}

/// "0.1.0 (commit 0123abc...)" or "0.1.0 (commit unknown: built without git metadata)",
/// built once (clap wants a `&'static str`).
pub fn describe() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| match git_commit() {
        Some(c) => format!("{VERSION} (commit {c})"),
        None => format!("{VERSION} (commit unknown: built without git metadata)"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn describes_version_and_commit() {
        let text = describe();
        assert!(text.starts_with(VERSION), "{text}");
        match git_commit() {
            Some(c) => {
                assert!(
                    c.len() >= 40 && c.chars().all(|ch| ch.is_ascii_hexdigit()),
                    "{c}"
                );
                assert!(text.contains(c));
            }
            None => assert!(text.contains("unknown")),
        }
    }
}
