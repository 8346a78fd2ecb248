//! Renders `modelDescription.xml` of each model from the variable table (the one source of truth).
