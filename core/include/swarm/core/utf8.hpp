// The one UTF-8 check of the project: mission texts (core's parser), flight-log strings
// (swarm::flightlog, whose proto3 string fields must hold UTF-8).
#pragma once

#include <string_view>

namespace swarm::core {

/// True if s is well-formed UTF-8: no overlong forms, no surrogates, nothing above U+10FFFF.
bool IsUtf8(std::string_view s);

}  // namespace swarm::core
