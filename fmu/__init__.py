"""FMI 2.0 and 3.0 co-simulation units of the plant.

`unit.PlantUnit` is the FMI-agnostic co-simulation unit (variables, initialisation,
stepping, state); `slave_fmi2` and `slave_fmi3` wrap it for pythonfmu and
pythonfmu3; `builder` packs a model description, the unit and armrobot's runtime
code into an FMU.
"""
