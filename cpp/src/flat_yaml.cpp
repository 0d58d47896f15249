#include "mmp/flat_yaml.hpp"

#include <optional>

#include "mmp/errors.hpp"
#include "mmp/text_rules.hpp"

namespace mmp {

namespace {

// The line without its comment (maps.py `_strip_yaml_comment`).
text::CodePoints strip_comment(const text::CodePoints& line) {
  char32_t quote = 0;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char32_t c = line[i];
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '\'' || c == '"') {
      quote = c;
    } else if (c == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
      return line.substr(0, i);
    }
  }
  return line;
}

text::CodePoints strip_quotes(const text::CodePoints& value) {
  std::size_t a = 0, b = value.size();
  const auto is_quote = [](char32_t c) {
    return c == '\'' || c == '"';
  };
  while (a < b && is_quote(value[a])) ++a;
  while (b > a && is_quote(value[b - 1])) --b;
  return value.substr(a, b - a);
}

}  // namespace

std::map<std::string, std::string> parse_flat_yaml(const std::string& bytes, const std::string& source) {
  const std::optional<text::CodePoints> decoded = text::decode_utf8(bytes);
  if (!decoded) throw InputError(source + ": not a text file");
  std::map<std::string, std::string> out;
  const std::vector<text::CodePoints> lines = text::split_python_lines(*decoded);
  for (std::size_t n = 0; n < lines.size(); ++n) {
    const text::CodePoints line = text::strip_python_space(strip_comment(lines[n]));
    if (line.empty()) continue;
    const std::size_t colon = line.find(U':');
    if (colon == text::CodePoints::npos) {
      throw InputError(source + ": line " + std::to_string(n + 1) + " is not 'key: value'");
    }
    const text::CodePoints key = text::strip_python_space(line.substr(0, colon));
    const text::CodePoints value = strip_quotes(text::strip_python_space(line.substr(colon + 1)));
    out[text::encode_utf8(key)] = text::encode_utf8(value);
  }
  return out;
}

}  // namespace mmp
