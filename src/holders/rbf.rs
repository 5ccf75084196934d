//! Gaussian radial-basis-function interpolation of grip strength.
