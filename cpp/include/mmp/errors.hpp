#pragma once
// Errors the core raises. InputError is bad input (a malformed file, a point
// outside the map, an option out of range); callers map it to exit status 2
// (mmp_plan) or to Python's mmp_astar.InputError (a ValueError).
#include <stdexcept>
#include <string>

namespace mmp {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace mmp
