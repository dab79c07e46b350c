#pragma once
// JSON text, read the one way every reader does (queries, timelines, name maps, the
// sketch pad's request bodies), with errors that name the place. nlohmann reports a
// number too large for a double ("1e309") by its text alone, so the parser keeps the
// path of the value it is in and the error names the field.

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace s2m::core {

// Parses `text`. Throws InputError naming `file`: "not valid JSON: ..." for a syntax
// error (nlohmann's message gives the line and column), and for a number out of the
// range of a double the field's path: "poses[0].strokes[1].points[3][0]: the number
// 1e309 is too large".
nlohmann::json parse_json(std::string_view text, const std::string& file);

}  // namespace s2m::core
