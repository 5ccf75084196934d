//! Pictures of jobs and candidates: glue between the pipeline and [`crate::preview`].
