// The safety filter of a running mission's agents as the server sees it (docs/server.md
// "Avoidance"): from each accepted state sample's safety_active, geofence_limited and
// safety_neighbor_id (docs/MATH.md §11), the episodes of each agent's filter, with the
// neighbours (and the fence) it gave way to. An episode starts with the first sample whose
// filter is active and ends once the agent's samples have shown it inactive for kRelease_s of
// mission time (a filter that lets go for a step or two is one episode), or when the mission
// ends. Each episode names a neighbour once, when it first binds.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include "swarm/core/agent_sample.hpp"

namespace swarm::server {

struct AvoidanceEvent {
  int agent = -1;
  int with = -1;          ///< the neighbour given way to (-1: none named)
  bool fence = false;     ///< a geofence face held it
  double t_s = 0.0;       ///< mission time
  bool starts = false;    ///< the first event of an episode
  bool released = false;  ///< the episode ended
  double active_s = 0.0;  ///< released: how long the episode lasted
};

class AvoidanceWatch {
 public:
  static constexpr double kRelease_s = 0.25;

  /// A sample the metrics accepted (newer than its agent's last one).
  void Add(const core::AgentSample& s);
  /// Ends every episode (the mission ended), each at its agent's newest sample.
  void Finish();
  /// The events since the last call, in order.
  void TakeEvents(std::vector<AvoidanceEvent>& out);

  [[nodiscard]] int engaged() const;           ///< agents in an episode now
  [[nodiscard]] int geofence_limited() const;  ///< agents whose newest sample a fence face held
  [[nodiscard]] std::uint64_t episodes() const { return episodes_; }

 private:
  struct Agent {
    bool active = false;
    double since_s = 0.0;
    double last_t_s = 0.0;           ///< its newest sample
    double inactive_since_s = -1.0;  ///< first inactive sample of the episode (-1: none)
    bool fence_named = false;
    bool fence_now = false;
    std::vector<int> named;
  };
  void Release(int id, Agent& a, double t_s);

  std::map<int, Agent> agents_;
  std::vector<AvoidanceEvent> pending_;
  std::uint64_t episodes_ = 0;
};

}  // namespace swarm::server
