// The one error type of the dsr library: bad input, bad settings, failed I/O.
// Broken internal invariants are bugs and are not reported through it.
#pragma once

#include <stdexcept>
#include <string>

namespace dsr {

class Error : public std::runtime_error {
public:
  // `where` names the file and object (e.g. "Box.gltf: accessors[3]"), `why` the reason.
  Error(const std::string &where, const std::string &why) : std::runtime_error(where + ": " + why) {}
};

} // namespace dsr
