// The paint studio (docs/studio.md): a paint's composition edited live in a browser. The scene is traced
// once into a ray map kept in memory; each change of a numeric field rebuilds the fast model of the edited
// paint and reshades only its slots, then recomputes its multi-angle CIELAB and ΔE00 against a reference
// (another paint, or measured samples). The HTTP side is the dashboard's server (apps/nacre/dashboard/)
// with the routes of Studio::Routes().
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "apps/nacre/dashboard/server.h"
#include "base/geometry.h"
#include "base/status.h"
#include "model/core/brdf.h"
#include "render/raymap.h"

namespace nacre::studio {

// A numeric field of a paint document, with the validator's range (data/schema/paint.schema.json).
struct Field {
  std::string path;                 // as the validator names it: "layers[1].pigments[0].pvc"
  std::vector<std::string> tokens;  // keys and indices from the root
  double value = 0;
  std::optional<double> min, max;  // the schema's bounds
  bool min_exclusive = false, max_exclusive = false;
  // The slider's ends: the bounds, an exclusive one moved in by 1e-3 of the span; no upper bound: four
  // times the larger of the value and the lower end, at least the lower end + 1.
  double slider_lo = 0, slider_hi = 1;
};

// Every number of the document that the schema types as a number, in document order. Fails when the
// text is not JSON.
StatusOr<std::vector<Field>> NumericFields(const std::string& paint_json);

// Whether `name` is a file name the studio may write in its directory: one path component of letters,
// digits, '.', '_' and '-', not starting with '.', at most 128 characters. The error says what is wrong.
Status CheckFileName(const std::string& name);

// PNG of 8-bit RGB rows, in memory.
StatusOr<std::string> EncodePng(int width, int height, const std::vector<unsigned char>& rgb8);

struct StudioOptions {
  std::string paint_path;
  std::string scene_path;      // empty: the default scene (a split sphere in the booth, 160 x 120)
  std::string reference_path;  // a paint (.json) or samples (.csv); empty: the start paint
  std::string dir = ".";       // where Save writes
  int threads = 2;
  double resolution_deg = 2;
  uint64_t seed = 1;
  // The fast model's settings for every model of the studio (the edited paint, the reference paint, the
  // start paint), so that an unchanged paint is at ΔE00 0 from itself: quadrature nodes (0: the model's
  // defaults; n: escape_nodes = trapped_nodes = n) and the wavelength step over 380-780 nm.
  int quadrature = 0;
  double wavelength_step_nm = 10;
  // The polar angles of the smooth remainder's solve (FastModelOptions::polar_nodes), used for every batch
  // (the ray map's entries and the CIELAB geometries alike), so that one solve serves a change: 0, each
  // batch solved at its own directions where the model would (the model's default: 16, above 32 distinct
  // polar angles).
  int polar_nodes = 0;
};

// Where the time of one change went, ms.
struct Timing {
  double parse_ms = 0, model_ms = 0, shade_ms = 0, tonemap_ms = 0, png_ms = 0, lab_ms = 0, total_ms = 0;
};

class Studio {
 public:
  // Loads the paint and the reference, traces the scene, shades the first image. Errors name the file.
  static StatusOr<std::unique_ptr<Studio>> Create(const StudioOptions& options);
  ~Studio();

  // The whole state as JSON: fields, geometries, CIELAB, ΔE00, spectra, the image's version, timing.
  std::string StateJson() const;
  // Sets one field ({"path": ..., "value": ...}) and reshades. A bad request (not JSON, unknown path, a
  // value the validator refuses) is an error whose message says why; the state is then unchanged.
  Status Set(const std::string& request_json, Timing* timing = nullptr);
  // Saves ({"file": NAME, "what": "paint" | "formulation"}) into the directory, atomically.
  StatusOr<std::string> Save(const std::string& request_json);
  std::string Png() const;
  size_t EntryCount() const;  // the ray map's direction entries

  // The studio's routes: GET /state.json (replacing the dashboard's), /image.png; POST /set, /save.
  std::vector<dashboard::Route> Routes();

 private:
  Studio() = default;
  Status Apply(const std::string& doc_text, Timing* timing);  // under mutex_
  std::string StateJsonLocked() const;

  struct Impl;
  std::unique_ptr<Impl> impl_;
  mutable std::mutex mutex_;
};

}  // namespace nacre::studio
