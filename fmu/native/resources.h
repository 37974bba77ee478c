/* Where an FMU's resources folder is, from what the importer passes or from the binary's
 * own location (binaries/<platform>/<id>.so beside resources/), on every platform. */
#ifndef ARMROBOT_RESOURCES_H
#define ARMROBOT_RESOURCES_H

#include <stdio.h>

/* The folder of an FMI 2.0 resource URI (file:///..., file://localhost/..., %-escapes decoded;
 * file:///C:/... on Windows), malloc'ed; NULL if it is not a local file URI. */
char *resources_from_uri(const char *uri);

/* ../../resources from this binary's folder, malloc'ed; NULL if it cannot be found. */
char *resources_beside_binary(void);

/* fopen of the UTF-8 path `folder`/`name` for reading in binary mode. */
FILE *resources_open(const char *folder, const char *name);

#endif
