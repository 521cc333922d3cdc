// Clock offset exchanges on swarm/timesync (timesync.hpp; docs/agents.md "Clocks").
#include "swarm/dds/timesync.hpp"

#include <unistd.h>

#include <chrono>
#include <random>

#include "swarm/dds/clock.hpp"

namespace swarm::dds {

std::string IssuerName(std::string_view program) {
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  return std::string(program) + "@" + (host[0] != '\0' ? std::string(host) : std::string("localhost"));
}

TimesyncServer::TimesyncServer(Participant& p, std::string issuer) : issuer_(std::move(issuer)) {
  writer_ = std::make_unique<Writer<idl::TimesyncResponse>>(p, std::string(kTimesyncResponseTopic),
                                                            kProfileTimesyncWriter, TimesyncWriterQos());
  reader_ = std::make_unique<Reader<idl::TimesyncRequest>>(
      p, std::string(kTimesyncRequestTopic), kProfileTimesyncReader, TimesyncReaderQos(),
      [this](const idl::TimesyncRequest& r, const eprosima::fastdds::dds::SampleInfo& info) {
        const std::int64_t t2 = RealNs();
        if (!info.valid_data) return;
        {
          std::lock_guard<std::mutex> lock(mu_);
          if (pending_.size() >= kMaxPending) {
            dropped_.fetch_add(1);
            return;
          }
          idl::TimesyncResponse& out = pending_.emplace_back();
          out.requester(r.requester());
          out.seq(r.seq());
          out.t1_ns(r.t1_ns());
          out.t2_ns(t2);
        }
        cv_.notify_one();
      });
  thread_ = std::thread([this] { Loop(); });
}

TimesyncServer::~TimesyncServer() {
  reader_.reset();  // no request arrives after this
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void TimesyncServer::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    cv_.wait(lock, [&] { return stop_ || !pending_.empty(); });
    if (stop_) return;
    idl::TimesyncResponse out = std::move(pending_.front());
    pending_.pop_front();
    lock.unlock();
    out.issuer(issuer_);
    out.t3_ns(RealNs());
    if (writer_->Write(out)) answered_.fetch_add(1);
    lock.lock();
  }
}

TimesyncClient::TimesyncClient(Participant& p, TimesyncClientOptions o) : o_(o) {
  std::random_device rd;
  requester_ = (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^ static_cast<std::uint64_t>(getpid()) ^
               static_cast<std::uint64_t>(MonoNs());
  writer_ = std::make_unique<Writer<idl::TimesyncRequest>>(p, std::string(kTimesyncRequestTopic),
                                                           kProfileTimesyncWriter, TimesyncWriterQos());
  reader_ = std::make_unique<Reader<idl::TimesyncResponse>>(
      p, std::string(kTimesyncResponseTopic), kProfileTimesyncReader, TimesyncReaderQos(),
      [this](const idl::TimesyncResponse& r, const eprosima::fastdds::dds::SampleInfo& info) {
        const std::int64_t t4 = RealNs();
        if (info.valid_data) OnResponse(r, t4);
      });
  thread_ = std::thread([this] { Loop(); });
}

TimesyncClient::~TimesyncClient() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
  reader_.reset();  // no response callback after this
}

void TimesyncClient::Loop() {
  idl::TimesyncRequest req;
  req.requester(requester_);
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    req.seq(++seq_);
    req.t1_ns(RealNs());
    sent_[req.seq()] = req.t1_ns();
    while (sent_.size() > kSentKept) sent_.erase(sent_.begin());
    ++stats_.requests;
    lock.unlock();
    writer_->Write(req);  // best effort: a refused write is one exchange less
    lock.lock();
    bool fast = false;
    for (const std::string& w : wanted_) {
      const auto it = issuers_.find(w);
      if (it == issuers_.end() || it->second.estimator.exchanges() == 0) fast = true;
    }
    // The first exchanges of a new issuer also go at the fast period, to fill the window.
    for (const auto& [name, i] : issuers_) {
      if (i.estimator.exchanges() < 3) fast = true;
    }
    const double period = fast ? o_.fast_period_s : o_.period_s;
    cv_.wait_for(lock, std::chrono::nanoseconds(static_cast<std::int64_t>(period * 1e9)),
                 [&] { return stop_ || poke_; });
    poke_ = false;
  }
}

void TimesyncClient::OnResponse(const idl::TimesyncResponse& r, std::int64_t t4_ns) {
  if (r.requester() != requester_) return;  // another process's exchange
  std::lock_guard<std::mutex> lock(mu_);
  ++stats_.responses;
  const auto sent = sent_.find(r.seq());
  if (sent == sent_.end() || sent->second != r.t1_ns()) {
    ++stats_.unmatched;
    return;
  }
  auto it = issuers_.find(r.issuer());
  if (it == issuers_.end()) {
    if (issuers_.size() >= kMaxIssuers) {
      auto oldest = issuers_.begin();
      for (auto j = issuers_.begin(); j != issuers_.end(); ++j) {
        if (j->second.last_ns < oldest->second.last_ns) oldest = j;
      }
      issuers_.erase(oldest);
    }
    it = issuers_.emplace(r.issuer(), PerIssuer{core::ClockOffsetEstimator(o_.estimator), 0}).first;
  }
  const core::ClockExchange e{r.t1_ns(), r.t2_ns(), r.t3_ns(), t4_ns};
  if (it->second.estimator.Add(e) != core::ClockExchangeVerdict::kUsed) ++stats_.refused;
  it->second.last_ns = t4_ns;
}

std::optional<core::ClockOffsetEstimate> TimesyncClient::Estimate(const std::string& issuer) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = issuers_.find(issuer);
  if (it == issuers_.end()) return std::nullopt;
  return it->second.estimator.Estimate();
}

void TimesyncClient::Want(const std::string& issuer) {
  bool wake = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    wake = wanted_.insert(issuer).second;
    while (wanted_.size() > kMaxIssuers) wanted_.erase(wanted_.begin());
    poke_ = poke_ || wake;
  }
  if (wake) cv_.notify_all();  // ask now, not at the end of a steady period
}

TimesyncClient::Stats TimesyncClient::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

}  // namespace swarm::dds
