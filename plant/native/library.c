/* plant/native/reduced.c as a shared library that armrobot.plant.c_plant loads with ctypes.
 * setuptools builds it as an extension module, which must name an init function: this one
 * makes no module (importing it would fail); nothing imports it. */
void *PyInit__reduced_c(void);
void *PyInit__reduced_c(void) { return 0; }
