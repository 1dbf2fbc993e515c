#include "kaboum/tamp/query_context.h"

namespace kaboum::tamp {

std::string FailureRecord::Call::Text() const {
  std::string text = name + "(";
  for (std::size_t i = 0; i < args.size(); ++i) text += (i ? ", " : "") + args[i];
  return text + ")";
}

FailureRecord::Call* FailureRecord::Find(const std::string& name,
                                         std::span<const std::string> args) {
  auto key = std::make_pair(name, std::vector<std::string>(args.begin(), args.end()));
  if (const auto it = index_.find(key); it != index_.end()) return &calls_[it->second];
  if (calls_.size() >= kMaxCalls) return nullptr;
  index_.emplace(key, calls_.size());
  calls_.push_back({std::move(key.first), std::move(key.second), false, {}});
  return &calls_.back();
}

void FailureRecord::Add(const std::string& name, std::span<const std::string> args,
                        std::vector<RecordedFailure> failures) {
  Call* c = Find(name, args);
  if (!c || c->resolved) return;
  c->resolved = true;
  c->failures = std::move(failures);
}

void FailureRecord::Note(const std::string& name, std::span<const std::string> args) {
  Find(name, args);
}

}  // namespace kaboum::tamp
