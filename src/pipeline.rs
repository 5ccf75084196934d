//! The connect pipeline: job -> objects -> holders -> rod -> assembly -> mesh.
