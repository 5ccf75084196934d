//! Error text: one line from an error and its chain of causes.
//!
//! Our error types follow one rule: a variant either shows its cause in its own message
//! (`#[error(transparent)]`, or a message with the cause's text and no `#[source]`), or names
//! the cause as `#[source]` and leaves it out of its message. [`chain`] then prints every cause
//! exactly once, as `anyhow`'s `{:#}` does at the command line.

/// `err` and its causes, joined by `": "`.
pub fn chain(err: &(dyn std::error::Error + 'static)) -> String {
    let mut text = err.to_string();
    let mut cause = err.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    #[derive(Debug, thiserror::Error)]
    #[error("outer")]
    struct Outer(#[source] Inner);
    #[derive(Debug, thiserror::Error)]
    #[error("inner")]
    struct Inner;

    #[test]
    fn every_cause_appears_once() {
        assert_eq!(super::chain(&Outer(Inner)), "outer: inner");
    }
}
