// The one exception type of the DDS layer.
#pragma once

#include <stdexcept>

namespace swarm::dds {

/// A DDS entity could not be created or configured (bad profile, bad domain, ...).
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace swarm::dds
