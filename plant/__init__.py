"""The Exudyn plant: build, assemble, audit and simulate a model description."""
