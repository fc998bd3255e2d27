// The free parameters of a fit: JSON paths into a paint composition ("layers[1].flakes[0].pvc"), each
// with the physical bounds it may move in. A path must name an existing number in the document; its
// default bounds come from its last key (pvc, thickness_nm, orientation_sigma_deg, ...), and a user's
// "--bounds path=lo:hi,..." overrides them. The table of defaults is in docs/fit.md.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "base/status.h"

namespace nacre {

struct FreeParameter {
  std::string path;  // as the user wrote it, e.g. "layers[1].flakes[0].stack[0].thickness_nm"
  double start = 0;  // the value in the start composition
  double lower = 0;  // bounds the fit keeps the value inside (inclusive; open physical bounds
  double upper = 0;  // are closed a small step inside, e.g. thickness_um >= 1e-3)
  bool bounds_from_user = false;
};

// One step of a path: a key ("layers") or an array index ([1]).
struct PathStep {
  std::string key;  // empty for an index
  long index = -1;  // >= 0 for an index
};

// Parses "a.b[2].c" into steps. Errors say where the syntax breaks.
StatusOr<std::vector<PathStep>> ParseParameterPath(std::string_view path);

// The RFC 6901 JSON pointer of a path ("/layers/1/flakes/0/pvc").
std::string ToJsonPointer(const std::vector<PathStep>& steps);

// Default bounds {lower, upper} for a path, chosen by its last named key; an error for a key without
// physical defaults (the user must then give --bounds for it).
StatusOr<std::pair<double, double>> DefaultBounds(const std::vector<PathStep>& steps);

// Splits "p1,p2,..." (whitespace around items ignored). Commas inside [...] are not expected.
std::vector<std::string> SplitList(std::string_view text, char separator = ',');

// Resolves the free parameters against a composition document (JSON text): every path must exist and
// hold a number (an error names the first that does not), gets default bounds, then `bounds_spec`
// ("path=lo:hi,path2=lo:hi"; either side may be empty to keep the default) overrides them. The start
// value is clamped into the bounds. Duplicated paths and bounds for paths that are not free are errors.
// Errors begin with the name of the option that gave the paths or the bounds (`free_option`,
// `bounds_option`: "--free" and "--bounds" for `nacre fit`, "--fit-free" ... for `nacre scan`).
StatusOr<std::vector<FreeParameter>> ResolveFreeParameters(std::string_view paint_json,
                                                           const std::vector<std::string>& paths,
                                                           std::string_view bounds_spec = {},
                                                           const std::string& free_option = "--free",
                                                           const std::string& bounds_option = "--bounds");

}  // namespace nacre
