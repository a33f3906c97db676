/* resource.h: the check of fmi2Instantiate's fmuResourceLocation, the URI of the unzipped
   FMU's resources folder. Accepted: a file: URI (file:///path, file:/path,
   file://localhost/path; on Windows file:///C:/path and file://server/share/path for a
   UNC path), percent-decoded (UTF-8), naming an existing folder that holds this build's
   resources: its build.txt (written by orchestration/native_build.py) names this build's
   GUID. The native FMUs read nothing else from it; the check catches a host that mixes up
   FMUs or builds. */
#ifndef AUVMS_RESOURCE_H
#define AUVMS_RESOURCE_H

#include <stddef.h>

/* 1 if `uri` is this FMU's resources folder; else 0 and the reason in problem, e.g.
   "resource location 'http://x/' is not a folder of this FMU (only file: URIs are
   supported)". */
int resource_location_ok(const char *uri, const char *guid, char *problem, size_t size);

#endif /* AUVMS_RESOURCE_H */
