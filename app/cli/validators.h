#pragma once
// Range checks for numeric options with plain messages: CLI11's own numeric validators let
// NaN through (every comparison with it is false), so each of these asks for a finite number.

#include <cmath>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

namespace wingbeat::cli {

// The fluid's density (kg/m^3) and kinematic viscosity (m^2/s) an option may give: from thin
// high-altitude air to water's density, from water's viscosity to a syrup's; far beyond is
// another unit or a typing error, whose forces would be numbers without meaning.
constexpr double kMinDensity = 0.01, kMaxDensity = 1500;
constexpr double kMinViscosity = 1e-7, kMaxViscosity = 1e-2;

// A finite number in [lo, hi]; `what` says what the option is, for the message.
inline CLI::Validator FiniteIn(double lo, double hi, const std::string& what = "") {
  std::ostringstream d;
  d << "in [" << lo << ", " << hi << "]";
  const std::string range = d.str();
  return CLI::Validator(
      [lo, hi, range, what](std::string& input) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not a number";
        if (!std::isfinite(v) || v < lo || v > hi)
          return (what.empty() ? std::string("the value") : what) + " must be a finite number " +
                 range + ", got " + input;
        return std::string();
      },
      "FLOAT " + range);
}

// A finite number > 0.
inline CLI::Validator FinitePositive(const std::string& what = "") {
  return CLI::Validator(
      [what](std::string& input) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not a number";
        if (!std::isfinite(v) || !(v > 0))
          return (what.empty() ? std::string("the value") : what) +
                 " must be a finite number > 0, got " + input;
        return std::string();
      },
      "FLOAT > 0");
}

// A finite number >= 0.
inline CLI::Validator FiniteNonNegative(const std::string& what = "") {
  return CLI::Validator(
      [what](std::string& input) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not a number";
        if (!std::isfinite(v) || !(v >= 0))
          return (what.empty() ? std::string("the value") : what) +
                 " must be a finite number >= 0, got " + input;
        return std::string();
      },
      "FLOAT >= 0");
}

// An integer in [lo, hi].
inline CLI::Validator IntIn(long lo, long hi, const std::string& what = "") {
  std::ostringstream d;
  d << "in [" << lo << ", " << hi << "]";
  const std::string range = d.str();
  return CLI::Validator(
      [lo, hi, range, what](std::string& input) -> std::string {
        long v = 0;
        if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not an integer";
        if (v < lo || v > hi)
          return (what.empty() ? std::string("the value") : what) + " must be an integer " +
                 range + ", got " + input;
        return std::string();
      },
      "INT " + range);
}

}  // namespace wingbeat::cli
