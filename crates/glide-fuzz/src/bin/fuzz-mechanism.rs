//! Fuzz target: a mechanism file's text through the mechanism loader (spec, checks, topology, assembly).

fn main() {
    glide_fuzz::fuzz(|input| {
        if let Some(text) = glide_fuzz::text(input) {
            let _ = glide_multibody::parse(text, "fuzz.ron");
        }
    });
}
