#pragma once
// How values are written into the readers' one-line error messages.
//  - format_g: printf's %g, "nan" whatever NaN's sign bit (Python's
//    format(v, "g"), so that both layers print a value alike);
//  - format_value: the fewest digits (6 or more) that read back as the value;
//  - quoted: a value from a file or a flag, single-quoted, bytes other than
//    printable ASCII as \xNN, cut after `limit` bytes.
#include <string>

namespace mmp::text {

std::string format_g(double v);

// A value in a message: %g with the fewest digits (6 or more) that read back
// as `v`, so 1e-308 is "1e-308" (not "0.000000") and 0.9999999 is not "1".
std::string format_value(double v);

// A value for an error message: single-quoted, control and non-ASCII bytes
// as \xNN, at most `limit` bytes of it shown (then "...").
std::string quoted(const std::string& value, std::size_t limit = 60);

}  // namespace mmp::text
