//! An error as people read it: the one line the CLI prints after `error:` and the Python
//! package puts in its `FlatbedError`.

/// An error and its causes, outermost first, joined by `: `; a cause whose text the message
/// before it already ends with (an error that prints its source) is not repeated.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if text.ends_with(&c) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&c);
    }
    text
}
