"""FMI 2.0 and 3.0 co-simulation units of the plant.

`unit.PlantUnit` is the FMI-agnostic co-simulation unit (variables, initialisation,
stepping, state); `slave` is what the FMU binary (`native/`, C, built at install) calls
for each FMI function; `modeldescription` writes modelDescription.xml; `builder` packs
the binary, the audited model description, the unit and armrobot's runtime code into
an FMU.
"""
