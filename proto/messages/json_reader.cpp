#include "proto/messages/json_reader.hpp"

#include <vector>

#include "proto/messages/json_writer.hpp"

namespace gaitd::proto {
namespace {

using Json = nlohmann::json;

constexpr std::size_t kMaxEchoBytes = 64;  // of a client's key or token quoted in a message

}  // namespace

std::string quote_text(std::string_view text) {
  std::string out;
  append_json_string(out, utf8_prefix(text, kMaxEchoBytes));
  if (text.size() > kMaxEchoBytes) out.insert(out.size() - 1, "…");
  return out;
}

namespace {

// Builds a DOM like nlohmann's own SAX DOM parser, but refuses nesting deeper than
// max_depth (before allocating it) and duplicate keys (nlohmann would silently keep the
// last one, so {"cmd":"ping","cmd":"record"} would be ambiguous), and never throws.
class BoundedDomBuilder final : public nlohmann::json_sax<Json> {
 public:
  explicit BoundedDomBuilder(int max_depth) : max_depth_(max_depth) {}

  bool null() override { return put(Json(nullptr)); }
  bool boolean(bool v) override { return put(Json(v)); }
  bool number_integer(number_integer_t v) override { return put(Json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return put(Json(v)); }
  bool number_float(number_float_t v, const string_t& /*text*/) override { return put(Json(v)); }
  bool string(string_t& v) override { return put(Json(std::move(v))); }
  bool binary(binary_t& /*v*/) override { return fail("binary values are not JSON"); }

  bool start_object(std::size_t /*elements*/) override { return open(Json::object()); }
  bool end_object() override {
    stack_.pop_back();
    return true;
  }
  bool start_array(std::size_t /*elements*/) override { return open(Json::array()); }
  bool end_array() override {
    stack_.pop_back();
    return true;
  }
  bool key(string_t& name) override {
    if (stack_.back()->contains(name)) return fail("duplicate key " + quote_text(name));
    key_ = std::move(name);
    return true;
  }

  bool parse_error(std::size_t /*position*/, const std::string& /*last_token*/,
                   const nlohmann::detail::exception& ex) override {
    // nlohmann's text: "[json.exception.parse_error.101] parse error at line 1, column 5: …".
    std::string_view what = ex.what();
    if (const auto close = what.find("] "); close != std::string_view::npos) what.remove_prefix(close + 2);
    error_ = "malformed JSON: " + std::string(utf8_prefix(what, 200));
    return false;
  }

  Json& root() { return root_; }
  const std::string& error() const { return error_; }

 private:
  bool fail(std::string message) {
    error_ = std::move(message);
    return false;
  }

  Json* insert(Json&& value) {
    if (stack_.empty()) {
      root_ = std::move(value);
      return &root_;
    }
    Json& parent = *stack_.back();
    if (parent.is_array()) {
      parent.push_back(std::move(value));
      return &parent.back();
    }
    Json& slot = parent[key_];
    slot = std::move(value);
    return &slot;
  }

  bool put(Json&& value) {
    insert(std::move(value));
    return true;
  }

  bool open(Json&& container) {
    if (static_cast<int>(stack_.size()) >= max_depth_)
      return fail("nesting deeper than " + std::to_string(max_depth_) + " levels");
    stack_.push_back(insert(std::move(container)));
    return true;
  }

  int max_depth_;
  Json root_;
  // Open containers, innermost last. Pointers stay valid: a parent gets no new element while a
  // child is open.
  std::vector<Json*> stack_;
  std::string key_;
  std::string error_;
};

}  // namespace

Expected<nlohmann::json> parse_json_bounded(std::string_view text, int max_depth) {
  // nlohmann's lexer takes a NUL byte for the end of input, so `{"cmd":"ping"}\0garbage` would
  // parse; a NUL is never valid JSON text (raw control characters are not allowed in strings either).
  if (const auto nul = text.find('\0'); nul != std::string_view::npos)
    return make_error(Errc::kProtocol, "malformed JSON: NUL byte at column " + std::to_string(nul + 1));
  BoundedDomBuilder builder(max_depth);
  if (!Json::sax_parse(text.begin(), text.end(), &builder)) return make_error(Errc::kProtocol, builder.error());
  return std::move(builder.root());
}

}  // namespace gaitd::proto
