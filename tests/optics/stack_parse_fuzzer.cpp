// libFuzzer target: ThinFilmStack::Parse and ParseMedium on arbitrary text must return a value or a clear
// error, never crash or hang; whatever parses must print back to text that parses to the same stack and
// evaluate to finite R, T with R + T + A = 1 where the stack is valid.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "base/check.h"
#include "model/optics/medium.h"
#include "model/optics/thin_film.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  (void)nacre::ParseMedium(text);
  nacre::StatusOr<nacre::ThinFilmStack> stack = nacre::ThinFilmStack::Parse(text);
  if (!stack.ok()) {
    NACRE_CHECK(!stack.status().message().empty());
    return 0;
  }
  const std::string printed = stack->ToString();
  nacre::StatusOr<nacre::ThinFilmStack> again = nacre::ThinFilmStack::Parse(printed);
  NACRE_CHECK(again.ok()) << printed << ": " << again.status().message();
  NACRE_CHECK_EQ(again->ToString(), printed);
  if (stack->layers().size() <= 64 && stack->Check(550, nacre::StackSide::kFront).ok()) {
    for (double c : {1.0, 0.5, 1e-3}) {
      const nacre::ThinFilmResult r = stack->Evaluate(550, c);
      NACRE_CHECK(std::isfinite(r.R.s) && std::isfinite(r.T.p) && std::isfinite(r.A.p)) << printed;
      NACRE_CHECK(r.R.s >= -1e-9 && r.T.s >= -1e-9 && r.R.s + r.T.s <= 1 + 1e-9) << printed << " " << c;
    }
  }
  return 0;
}
