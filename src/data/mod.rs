//! Datasets from the public sources in `../shared/data` (Motion data issue). So far: captions, clip
//! normalisation (facing +Z, on the ground) and windows. Still to come: the Bandai archive reader, template
//! bodies, the handle-motion cache and `tapmo data build`.

pub mod captions;
pub mod clips;
