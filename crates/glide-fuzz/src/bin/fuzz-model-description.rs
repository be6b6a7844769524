//! Fuzz target: an FMU's modelDescription.xml text through the model-description parser.

fn main() {
    glide_fuzz::fuzz(|input| {
        if let Some(text) = glide_fuzz::text(input) {
            let _ = glide_fmi::ModelDescription::parse(text);
        }
    });
}
