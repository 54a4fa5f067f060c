#pragma once
// One name table per enum: the names a scenario file writes, to_string() prints, HDF5 attributes
// store and messages list all come from the same table next to the enum's definition, e.g.
//     inline constexpr math::EnumNames<IntegrationMethod, 2> kIntegrationMethodNames{{
//         {IntegrationMethod::adams, "adams"}, {IntegrationMethod::bdf, "bdf"}}};
// so that a new value is named once.

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace ptsim::math {

template <class E>
struct EnumName {
  E value;
  const char* name;
};

template <class E, std::size_t N>
using EnumNames = std::array<EnumName<E>, N>;

// The name of `value` in `table` ("?" for a value the table does not list: a bug).
template <class E, std::size_t N>
constexpr const char* name_of(const EnumNames<E, N>& table, E value) {
  for (const auto& entry : table)
    if (entry.value == value) return entry.name;
  return "?";
}

// The value named `name`, or nothing.
template <class E, std::size_t N>
std::optional<E> value_named(const EnumNames<E, N>& table, std::string_view name) {
  for (const auto& entry : table)
    if (name == entry.name) return entry.value;
  return std::nullopt;
}

// "a, b, c": the names in the table's order, for messages.
template <class E, std::size_t N>
std::string names_list(const EnumNames<E, N>& table) {
  std::string out;
  for (std::size_t i = 0; i < N; ++i) out += std::string(i ? ", " : "") + table[i].name;
  return out;
}

}  // namespace ptsim::math
