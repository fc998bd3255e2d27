#include <algorithm>
#include <charconv>
#include <string>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>
#include <vector>

#include "model/paint/paint.h"
#include "model/paint/paint_internal.h"

namespace nacre::paint_internal {
namespace {

// ---------------------------------------------------------------------------------------------------
// Schema validation with valijson, and the translation of its findings into "path: what was expected".

struct CompiledSchema {
  json doc;
  valijson::Schema schema;
};

const CompiledSchema& PaintSchema() {
  static const CompiledSchema* compiled = [] {
    auto* c = new CompiledSchema;
    c->doc = json::parse(PaintSchemaJson());
    valijson::SchemaParser parser(valijson::SchemaParser::kDraft7);
    valijson::adapters::NlohmannJsonAdapter adapter(c->doc);
    parser.populateSchema(adapter, c->schema);
    return c;
  }();
  return *compiled;
}

// Walks the schema beside a document: $ref resolved, a oneOf's branch picked by the value's type, an
// object's property schemas.
class SchemaNav {
 public:
  explicit SchemaNav(const json& root) : root_(root) {}

  const json* Resolve(const json& node) const {
    const json* n = &node;
    for (int guard = 0; guard < 16 && n->is_object() && n->contains("$ref"); ++guard) {
      const std::string ref = (*n)["$ref"].get<std::string>();
      const std::string prefix = "#/definitions/";
      if (ref.rfind(prefix, 0) != 0) break;
      n = &root_["definitions"][ref.substr(prefix.size())];
    }
    return n;
  }

  static bool TypeMatches(const json& schema, const json& v) {
    if (!schema.contains("type")) return true;
    const std::string t = schema["type"].get<std::string>();
    if (t == "number") return v.is_number();
    if (t == "integer") return v.is_number_integer();
    if (t == "string") return v.is_string();
    if (t == "object") return v.is_object();
    if (t == "array") return v.is_array();
    if (t == "boolean") return v.is_boolean();
    if (t == "null") return v.is_null();
    return true;
  }

  // The schema that applies to v: the node itself, or the branch of its oneOf of v's type (nullptr when
  // no branch has v's type).
  const json* Branch(const json& node, const json& v) const {
    const json* n = Resolve(node);
    if (n->contains("oneOf")) {
      for (const json& b : (*n)["oneOf"]) {
        const json* rb = Resolve(b);
        if (TypeMatches(*rb, v)) return rb;
      }
      return nullptr;
    }
    return n;
  }

  const json* PropertySchema(const json& object_schema, const std::string& key) const {
    if (object_schema.contains("properties") && object_schema["properties"].contains(key)) {
      return &object_schema["properties"][key];
    }
    if (object_schema.contains("additionalProperties") && object_schema["additionalProperties"].is_object()) {
      return &object_schema["additionalProperties"];
    }
    return nullptr;
  }

 protected:
  const json& root_;
};

class SchemaExplainer : public SchemaNav {
 public:
  explicit SchemaExplainer(const json& root) : SchemaNav(root) {}

  // The message for a schema violation found by valijson at `tokens` (keys and indices) of `instance`.
  std::string Explain(const json& instance, const std::vector<std::string>& tokens,
                      const std::string& fallback) const {
    const json* node = &root_;
    const json* value = &instance;
    std::string path;
    for (const std::string& token : tokens) {
      const json* branch = Branch(*node, *value);
      if (branch == nullptr) break;
      const json* child = nullptr;
      if (value->is_object() && value->contains(token)) {
        child = PropertySchema(*branch, token);
        if (child == nullptr) break;
        value = &(*value)[token];
        path = Key(path, token);
      } else if (value->is_array()) {
        size_t i = 0;
        const auto r = std::from_chars(token.data(), token.data() + token.size(), i);
        if (r.ec != std::errc() || i >= value->size() || !branch->contains("items")) break;
        child = &(*branch)["items"];
        value = &(*value)[i];
        path = Index(path, i);
      } else {
        break;
      }
      node = child;
    }
    std::string msg = ExplainNode(*node, *value, path);
    if (msg.empty()) msg = Where(path) + ": " + fallback;
    return msg;
  }

 private:
  static std::string Range(const json& s) {
    std::string lo = "(-inf", hi = "inf)";
    if (s.contains("minimum")) lo = "[" + s["minimum"].dump();
    if (s.contains("exclusiveMinimum")) lo = "(" + s["exclusiveMinimum"].dump();
    if (s.contains("maximum")) hi = s["maximum"].dump() + "]";
    if (s.contains("exclusiveMaximum")) hi = s["exclusiveMaximum"].dump() + ")";
    return lo + ", " + hi;
  }
  static bool HasRange(const json& s) {
    return s.contains("minimum") || s.contains("exclusiveMinimum") || s.contains("maximum") ||
           s.contains("exclusiveMaximum");
  }
  static bool InRange(const json& s, double v) {
    if (s.contains("minimum") && !(v >= s["minimum"].get<double>())) return false;
    if (s.contains("exclusiveMinimum") && !(v > s["exclusiveMinimum"].get<double>())) return false;
    if (s.contains("maximum") && !(v <= s["maximum"].get<double>())) return false;
    if (s.contains("exclusiveMaximum") && !(v < s["exclusiveMaximum"].get<double>())) return false;
    return true;
  }

  // What a value of this schema must be, as a phrase ("a number in [0, 1)").
  std::string Expected(const json& node) const {
    const json* n = Resolve(node);
    if (n->contains("x-expected")) return (*n)["x-expected"].get<std::string>();
    if (n->contains("const")) return (*n)["const"].dump();
    const std::string t = n->contains("type") ? (*n)["type"].get<std::string>() : "";
    if (t == "number") return HasRange(*n) ? "a number in " + Range(*n) : "a number";
    if (t == "string") return n->contains("minLength") ? "a non-empty string" : "a string";
    if (t == "array") {
      std::string s = "an array";
      if (n->contains("minItems")) s += " of at least " + (*n)["minItems"].dump() + " item(s)";
      if (n->contains("items")) {
        const json* item = Resolve((*n)["items"]);
        if (item->value("type", "") == "object") s += " of objects";
      }
      return s;
    }
    if (t == "object") return "an object";
    return "a valid value";
  }

  std::string ExplainNode(const json& node, const json& v, const std::string& path) const {
    const json* s = Branch(node, v);
    if (s == nullptr) return Where(path) + ": expected " + Expected(node) + ", got " + TypeName(v);
    if (s->contains("const") && v != (*s)["const"]) {
      return Where(path) + ": " + Show(v) + " is not the expected " + (*s)["const"].dump();
    }
    if (s->contains("enum")) {
      const json& options = (*s)["enum"];
      if (std::find(options.begin(), options.end(), v) == options.end()) {
        return Where(path) + ": " + Show(v) + " is not one of the expected " + Expected(*s);
      }
    }
    if (!TypeMatches(*s, v)) return Where(path) + ": expected " + Expected(*s) + ", got " + TypeName(v);
    if (v.is_number() && !InRange(*s, v.get<double>())) {
      return Where(path) + ": " + v.dump() + " is outside " + Range(*s);
    }
    if (v.is_string() && s->contains("minLength") && v.get<std::string>().empty()) {
      return Where(path) + ": expected a non-empty string";
    }
    if (v.is_array() && s->contains("minItems") && v.size() < (*s)["minItems"].get<size_t>()) {
      return Where(path) + ": expected " + Expected(*s) + ", got " + std::to_string(v.size()) + " item(s)";
    }
    if (v.is_object()) {
      const json empty = json::object();
      const json& props = s->contains("properties") ? (*s)["properties"] : empty;
      const bool closed = s->contains("additionalProperties") && (*s)["additionalProperties"] == false;
      if (closed) {
        for (const auto& [k, child] : v.items()) {
          if (props.contains(k)) continue;
          std::string known;
          for (const auto& [pk, ps] : props.items()) known += (known.empty() ? "" : ", ") + pk;
          return Key(path, k) + ": unknown field; expected one of: " + known;
        }
      }
      if (s->contains("required")) {
        for (const json& r : (*s)["required"]) {
          const std::string k = r.get<std::string>();
          if (v.contains(k)) continue;
          std::string what = props.contains(k) ? Expected(props[k]) : "a value";
          return Key(path, k) + ": missing; expected " + what;
        }
      }
    }
    return "";
  }
};

void WalkNumbers(const SchemaNav& nav, const json& node, const json& v, const std::string& path,
                 std::vector<std::string>& tokens, std::vector<PaintNumberField>& out) {
  const json* s = nav.Branch(node, v);
  if (s == nullptr) return;
  if (v.is_number() && s->value("type", "") == "number") {
    PaintNumberField f;
    f.path = path;
    f.tokens = tokens;
    f.value = v.get<double>();
    if (s->contains("minimum")) f.min = (*s)["minimum"].get<double>();
    if (s->contains("exclusiveMinimum"))
      f.min = (*s)["exclusiveMinimum"].get<double>(), f.min_exclusive = true;
    if (s->contains("maximum")) f.max = (*s)["maximum"].get<double>();
    if (s->contains("exclusiveMaximum"))
      f.max = (*s)["exclusiveMaximum"].get<double>(), f.max_exclusive = true;
    out.push_back(std::move(f));
  } else if (v.is_object()) {
    for (const auto& [k, child] : v.items()) {
      const json* cs = nav.PropertySchema(*s, k);
      if (cs == nullptr) continue;
      tokens.push_back(k);
      WalkNumbers(nav, *cs, child, Key(path, k), tokens, out);
      tokens.pop_back();
    }
  } else if (v.is_array() && s->contains("items")) {
    for (size_t i = 0; i < v.size(); ++i) {
      tokens.push_back(std::to_string(i));
      WalkNumbers(nav, (*s)["items"], v[i], Index(path, i), tokens, out);
      tokens.pop_back();
    }
  }
}

}  // namespace

std::vector<PaintNumberField> NumberFieldsOf(const json& doc) {
  const CompiledSchema& compiled = PaintSchema();
  std::vector<PaintNumberField> out;
  std::vector<std::string> tokens;
  WalkNumbers(SchemaNav(compiled.doc), compiled.doc, doc, "", tokens, out);
  return out;
}

Status ValidatePaintSchema(const json& doc) {
  const CompiledSchema& compiled = PaintSchema();
  valijson::Validator validator(valijson::Validator::kStrongTypes);
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter adapter(doc);
  if (validator.validate(compiled.schema, adapter, &results)) return Status::Ok();

  std::vector<valijson::ValidationResults::Error> errors;
  valijson::ValidationResults::Error e;
  while (results.popError(e)) errors.push_back(e);
  if (errors.empty()) return Status::Error("(document): does not match the nacre.paint/1 schema");
  auto tokens = [](const valijson::ValidationResults::Error& err) {
    std::vector<std::string> t;
    for (const std::string& c : err.context) {
      if (c == "<root>") continue;
      t.push_back(c.size() >= 2 && c.front() == '[' && c.back() == ']' ? c.substr(1, c.size() - 2) : c);
    }
    return t;
  };
  // Report the first finding in document order, made as specific as possible: among the findings at
  // or below its location (e.g. inside a oneOf's branches), the deepest.
  const std::vector<std::string> first = tokens(errors.front());
  size_t best = 0;
  size_t best_depth = first.size();
  for (size_t i = 1; i < errors.size(); ++i) {
    const std::vector<std::string> t = tokens(errors[i]);
    if (t.size() > best_depth && std::equal(first.begin(), first.end(), t.begin())) {
      best = i;
      best_depth = t.size();
    }
  }
  const SchemaExplainer explainer(compiled.doc);
  return Status::Error(explainer.Explain(doc, tokens(errors[best]), errors[best].description));
}

}  // namespace nacre::paint_internal
