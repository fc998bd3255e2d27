// The built-in spectrum library: named spectra a composition may use wherever it takes a spectrum
// ("absorption_per_um": "example_blue_absorption"). "white" and "black" are exact (1 and 0); every other
// entry is Nacre's own synthetic example data, shaped like the named pigment class but not measured —
// fit for examples and tests, not for matching a real paint. docs/composition.md lists them.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "model/spectra/spectrum.h"

namespace nacre {

struct LibrarySpectrum {
  std::string name;
  std::string description;  // what it is, its unit and its source
  PiecewiseLinearSpectrum spectrum;
};

// nullptr for an unknown name.
const LibrarySpectrum* FindLibrarySpectrum(std::string_view name);
// Every entry, in the library's order.
const std::vector<LibrarySpectrum>& LibrarySpectra();

}  // namespace nacre
