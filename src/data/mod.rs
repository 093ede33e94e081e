//! Datasets from the public sources in `../shared/data` (Motion data issue). So far: captions.
//! Still to come: Bandai archive reader, clip normalisation and windows, template bodies, the handle-motion
//! cache and `tapmo data build`.

pub mod captions;
