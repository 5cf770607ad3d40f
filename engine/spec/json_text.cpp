// Step 1 of parse_spec() (parse.hpp): JSON text to a document, with overflowing
// numbers kept (as +-inf, reported by step 4a) and the nesting bounded.
#include <cstring>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "spec/parse_steps.hpp"

namespace tube::spec_detail {

namespace {

using nlohmann::json;

// Step 1: JSON text. nlohmann refuses a number that overflows a double ("1e999":
// out_of_range 406) and stops there. Such a document is JSON all the same (RFC
// 8259 leaves the range of numbers to the reader), so it deserves issues at the
// pointers of the values (HTTP 422) with everything else reported too, not one
// "bad JSON" (400). So each overflowing literal is swapped for a marker string,
// the text parsed again, and the markers turned into +-inf, which step 4a reports.
// (A syntax error later on the same line then reports a column shifted by the
// marker's length; lines are unaffected.)

constexpr const char* kOverflowMark = "\x01tube-overflow:";

// Deepest nesting of objects and arrays a spec may have (a run spec needs 6:
// /bodies/0/shape/polyhedron/faces/0). The later steps walk the document
// recursively; without a bound, a body of a million '[' (1 MB, under the server's
// --max-body) overflowed the stack and killed the process (found while writing
// the fuzz harness of issue 17).
constexpr int kMaxDepth = 64;
const std::string kTooDeep = "the document nests objects and arrays deeper than " + std::to_string(kMaxDepth) +
                             " levels (a run spec needs at most 6)";

// nlohmann's own DOM builder, except that it remembers where a number overflowed
// instead of throwing (the parser calls parse_error() of the handler type it is
// given, so this hides the base's).
class OverflowAwareDom : public nlohmann::detail::json_sax_dom_parser<json> {
 public:
  using Base = nlohmann::detail::json_sax_dom_parser<json>;
  explicit OverflowAwareDom(json& root) : Base(root, /*allow_exceptions=*/true) {}

  // Nesting is bounded (kMaxDepth): what follows walks the document recursively.
  bool start_object(std::size_t n) { return ++depth_ <= kMaxDepth ? Base::start_object(n) : too_deep(); }
  bool start_array(std::size_t n) { return ++depth_ <= kMaxDepth ? Base::start_array(n) : too_deep(); }
  bool end_object() {
    --depth_;
    return Base::end_object();
  }
  bool end_array() {
    --depth_;
    return Base::end_array();
  }
  bool too_deep() {
    nested_too_deep = true;
    return false;
  }

  template <class Exception>
  bool parse_error(std::size_t position, const std::string& token, const Exception& ex) {
    if (ex.id == 406) {
      overflow_end = position;  // bytes read: the end of the number's token
      overflow_token = token;
      return false;
    }
    return Base::parse_error(position, token, ex);  // throws json::parse_error
  }

  std::optional<std::size_t> overflow_end;
  std::string overflow_token;
  bool nested_too_deep = false;

 private:
  int depth_ = 0;
};

void restore_overflows(json& value) {
  if (value.is_string()) {
    const std::string& s = value.get_ref<const std::string&>();
    if (s.rfind(kOverflowMark, 0) == 0) {
      const std::size_t n = std::strlen(kOverflowMark);
      const double inf = std::numeric_limits<double>::infinity();
      value = s.size() > n && s[n] == '-' ? -inf : inf;
    }
  } else if (value.is_structured()) {
    for (json& child : value) restore_overflows(child);
  }
}

}  // namespace

json parse_json_text(std::string text) {
  try {
    for (;;) {
      json doc;
      OverflowAwareDom sax(doc);
      if (json::sax_parse(text, &sax)) {
        restore_overflows(doc);
        return doc;
      }
      if (sax.nested_too_deep) fail("", kTooDeep);
      const std::string token = sax.overflow_token;
      const std::size_t end = sax.overflow_end.value_or(0);
      if (token.empty() || end < token.size() ||
          text.compare(end - token.size(), token.size(), token) != 0) {
        fail("", "invalid JSON: number overflow parsing '" + token + "'", true);
      }
      text.replace(end - token.size(), token.size(),
                   "\"\\u0001tube-overflow:" + token + "\"");
    }
  } catch (const json::exception& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line 3, column 5:
    // ..."; the bracketed id means nothing to a user.
    std::string what = e.what();
    if (const auto close = what.find("] "); what.rfind("[json.exception", 0) == 0 &&
                                            close != std::string::npos) {
      what = what.substr(close + 2);
    }
    fail("", "invalid JSON: " + what, true);
  }
}

// The same bound for a document built elsewhere (the server parses its request
// body itself), checked without recursion.
void check_depth(const json& doc) {
  std::vector<std::pair<const json*, int>> stack{{&doc, 0}};
  while (!stack.empty()) {
    const auto [v, d] = stack.back();
    stack.pop_back();
    if (!v->is_structured()) continue;
    if (d >= kMaxDepth) fail("", kTooDeep);
    for (const json& child : *v) stack.emplace_back(&child, d + 1);
  }
}

}  // namespace tube::spec_detail
