#pragma once
// Text output shared by the commands: numbers that may be null (JSON has no NaN, so cupd sends
// null for a value it could not compute), and a readable listing of any result object.

#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

namespace cup::cupctl {

// `value` with printf's %.{digits}g, "n/a" when it is null or no number.
std::string number(const nlohmann::json& value, int digits = 6);
// `value` with a fixed number of decimals, "n/a" when it is null or no number.
std::string fixed(const nlohmann::json& value, int decimals);
// A scalar as a person reads it: strings unquoted, numbers as number(), null as "n/a".
std::string scalar(const nlohmann::json& value);
// Appends `item` to a `separator`-separated list.
void appendItem(std::string& list, const std::string& separator, const std::string& item);
// "key  value" lines for an object (nested objects indented, short arrays inline).
void printFields(std::ostream& out, const nlohmann::json& object, int indent = 0);
// Prints `result` as one line of JSON (--json), else with printFields (or indented JSON when it
// is no object).
void printResult(std::ostream& out, const nlohmann::json& result, bool json);

}  // namespace cup::cupctl
