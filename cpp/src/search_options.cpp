// The search options' names and bundles (mmp/search.hpp): the one spelling
// of each option value, the heuristic "auto" stands for, and the modes.
#include <string>

#include "mmp/errors.hpp"
#include "mmp/search.hpp"

namespace mmp {

Heuristic parse_heuristic(const std::string& name) {
  if (name == "euclidean") return Heuristic::Euclidean;
  if (name == "octile") return Heuristic::Octile;
  if (name == "manhattan") return Heuristic::Manhattan;
  if (name == "auto") return Heuristic::Auto;
  throw InputError("heuristic '" + name + "' is not one of euclidean, octile, manhattan, auto");
}

Heuristic resolve_heuristic(Heuristic h, Diagonal d, bool paper_rules) {
  if (h != Heuristic::Auto) return h;
  if (paper_rules) return Heuristic::Euclidean;
  return d == Diagonal::Never ? Heuristic::Manhattan : Heuristic::Octile;
}

Heuristic resolve_heuristic(const SearchOptions& options) {
  const bool fast = options.prefer_larger_g && options.skip_stale;
  return resolve_heuristic(options.heuristic, options.diagonal, options.compat != Compat::Off || !fast);
}

Diagonal parse_diagonal(const std::string& name) {
  if (name == "always") return Diagonal::Always;
  if (name == "no-corner-cut") return Diagonal::NoCornerCut;
  if (name == "never") return Diagonal::Never;
  throw InputError("diagonal policy '" + name + "' is not one of always, no-corner-cut, never");
}

Decay parse_decay(const std::string& name) {
  if (name == "per-switch") return Decay::PerSwitch;
  if (name == "normalised" || name == "normalized") return Decay::Normalised;
  if (name == "progress") return Decay::Progress;
  throw InputError("decay schedule '" + name + "' is not one of per-switch, normalised, progress");
}

const char* to_string(Decay d) {
  switch (d) {
    case Decay::PerSwitch: return "per-switch";
    case Decay::Normalised: return "normalised";
    case Decay::Progress: return "progress";
  }
  return "?";
}

const char* to_string(Heuristic h) {
  switch (h) {
    case Heuristic::Euclidean: return "euclidean";
    case Heuristic::Octile: return "octile";
    case Heuristic::Manhattan: return "manhattan";
    case Heuristic::Auto: return "auto";
  }
  return "?";
}

const char* to_string(Diagonal d) {
  switch (d) {
    case Diagonal::Always: return "always";
    case Diagonal::NoCornerCut: return "no-corner-cut";
    case Diagonal::Never: return "never";
  }
  return "?";
}

const char* to_string(Stop s) {
  switch (s) {
    case Stop::None: return "";
    case Stop::Operations: return "operations";
    case Stop::Time: return "time";
    case Stop::Cancelled: return "cancelled";
  }
  return "?";
}

void apply_mode(const std::string& name, SearchOptions& options) {
  if (name == "reference") {
    options.prefer_larger_g = false;
    options.skip_stale = false;
    return;
  }
  if (name == "fast") {
    options.prefer_larger_g = true;
    options.skip_stale = true;
    return;
  }
  throw InputError("search mode '" + name + "' is not one of reference, fast");
}

}  // namespace mmp
