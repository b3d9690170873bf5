// Text helpers shared by the TRC and CSV readers and writers (not
// installed): line splitting, trimming, exact number parsing/formatting.
#pragma once

#include <charconv>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "exclone/core/markers.h"

namespace exclone::capture::internal {

/// Splits into lines on \n, dropping a trailing \r from each.
std::vector<std::string_view> SplitLines(std::string_view text);
/// Splits on `sep`; with `quotes`, fields in double quotes may hold `sep`
/// and "" stands for one quote.
std::vector<std::string> SplitFields(std::string_view line,
                                     char sep,
                                     bool quotes);
/// Splits on runs of blanks (spaces and tabs).
std::vector<std::string> SplitBlanks(std::string_view line);
std::string Trim(std::string_view s);
std::string Lower(std::string_view s);
/// Parses the whole (trimmed) field as a double (a leading '+' is allowed).
std::optional<double> ParseNumber(std::string_view s);
/// Shortest decimal form that parses back to exactly `v`.
std::string FormatNumber(double v);
/// mm per unit for "mm", "cm", "dm", "m", "in", "ft" (and long names);
/// nullopt for anything else.
std::optional<double> UnitToMm(std::string_view unit);
/// Makes labels unique by appending _2, _3...; returns true if any changed.
bool MakeUnique(std::vector<std::string>* labels);
/// Appends one line per frame: frame number, time (s), then x y z of every
/// marker (mm), fields separated by `sep`; an invalid marker is three empty
/// fields. Shared by the CSV and TRC writers.
void AppendMarkerRows(const MarkerSequence& seq, char sep, std::string* out);

}  // namespace exclone::capture::internal
