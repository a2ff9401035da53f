// SPDX-License-Identifier: GPL-3.0-or-later
// Typed reads of JSON values that came from a user's file.
//
// nlohmann's get<T>() turns any JSON number into any arithmetic T with a static_cast, which is undefined
// behaviour when the value does not fit (8.5e61 into an unsigned 64-bit integer, 1e10 into an int; the model
// fuzzer found the first). json_value<T>(v) converts only values that fit:
//   - integral T (not bool): a JSON integer within T's range; a float is accepted only if it is a whole number
//     within that range (writers that print 3 as 3.0 stay readable);
//   - double: any JSON number (a finite double by construction of the parser); float is not offered (a double
//     beyond its range would not fit);
//   - bool and std::string: exactly that JSON type;
//   - std::vector<U>: a JSON array whose every element reads as U.
// Anything else throws JsonValueError, a nlohmann::json::exception, so the handlers that already turn
// nlohmann's type errors into messages naming the file report it the same way.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

namespace coverbal::model {

class JsonValueError : public nlohmann::json::exception {
 public:
  explicit JsonValueError(const std::string& what) : nlohmann::json::exception(0, what.c_str()) {}
};

namespace json_value_detail {

template <class T>
struct is_vector : std::false_type {};
template <class U, class A>
struct is_vector<std::vector<U, A>> : std::true_type {};

inline std::string describe(const nlohmann::json& v) {
  std::string text = v.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

template <class T>
T integer(const nlohmann::json& v) {
  using L = std::numeric_limits<T>;
  const auto out_of_range = [&] {
    return JsonValueError(describe(v) + " is not an integer in [" + std::to_string(L::min()) + ", " +
                          std::to_string(L::max()) + "]");
  };
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(L::max())) throw out_of_range();
    return static_cast<T>(u);
  }
  if (v.is_number_integer()) {
    const auto s = v.get<std::int64_t>();
    if constexpr (std::is_unsigned_v<T>) {
      if (s < 0) throw out_of_range();
      if (static_cast<std::uint64_t>(s) > static_cast<std::uint64_t>(L::max())) throw out_of_range();
    } else {
      if (s < static_cast<std::int64_t>(L::min()) || s > static_cast<std::int64_t>(L::max())) throw out_of_range();
    }
    return static_cast<T>(s);
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    // The bounds are powers of two (or zero), exactly representable; max() + 1 is the exclusive upper bound.
    const double lo = static_cast<double>(L::min());
    const double hi = 2.0 * static_cast<double>(L::max() / 2 + 1);
    if (!(d == std::floor(d) && d >= lo && d < hi)) throw out_of_range();
    return static_cast<T>(d);
  }
  throw JsonValueError(describe(v) + " is not a number");
}

}  // namespace json_value_detail

template <class T>
T json_value(const nlohmann::json& v) {
  using namespace json_value_detail;
  if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) throw JsonValueError(describe(v) + " is not true or false");
    return v.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    return integer<T>(v);
  } else if constexpr (std::is_same_v<T, double>) {  // not float: a double beyond FLT_MAX would not fit
    if (!v.is_number()) throw JsonValueError(describe(v) + " is not a number");
    return v.get<double>();
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) throw JsonValueError(describe(v) + " is not a string");
    return v.get<std::string>();
  } else if constexpr (is_vector<T>::value) {
    if (!v.is_array()) throw JsonValueError(describe(v) + " is not an array");
    T out;
    out.reserve(v.size());
    for (const auto& e : v) out.push_back(json_value<typename T::value_type>(e));
    return out;
  } else {
    static_assert(!sizeof(T), "json_value: unsupported type");
  }
}

// The value under `key` of object `o`, read as T; a missing key or a non-object throws like json::at.
template <class T>
T json_value(const nlohmann::json& o, const char* key) {
  try {
    return json_value<T>(o.at(key));
  } catch (const JsonValueError& e) {
    throw JsonValueError(std::string("'") + key + "': " + e.what());
  }
}

}  // namespace coverbal::model
