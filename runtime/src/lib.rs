//! Physically based component path tracer.
