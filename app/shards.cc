#include "app/shards.h"

#include <algorithm>
#include <cassert>
#include <map>

#include "engine/rank/action_labels.h"

namespace s2m::app {

namespace {

using nlohmann::json;

// The lists `key` of every file's answer (`at` picks the object holding it), merged.
json merge_lists(const std::vector<const json*>& holders, const std::vector<std::string>& databases, int top,
                 const std::vector<FileRerank>* rerank, const engine::ConsensusOptions& consensus, int vary_actions) {
  struct Item {
    double score;
    size_t file, rank;
    const json* value;
  };
  std::vector<Item> items;
  for (size_t f = 0; f < holders.size(); ++f) {
    const json& list = holders[f]->at("results");
    for (size_t r = 0; r < list.size(); ++r) items.push_back({list[r].at("score").get<double>(), f, r, &list[r]});
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.file != b.file ? a.file < b.file : a.rank < b.rank;
  });
  // Re-ranked as engine::Searcher::search re-ranks one file's list.
  std::vector<double> risk, estimate;
  if (rerank && consensus.candidates > 1 && items.size() > 1) {
    std::vector<float> scores;
    std::vector<core::JointPositions> poses;
    for (const Item& it : items) {
      scores.push_back(static_cast<float>(it.score));  // the file's float, exactly
      if (poses.size() < static_cast<size_t>(consensus.candidates))
        poses.push_back((*rerank)[it.file].poses.at(it.rank));
    }
    // The risk each file's error model reads (its own temperature); the order is the same for all.
    const engine::ConsensusOrder order = engine::consensus_order(poses, scores, consensus);
    std::vector<Item> reordered;
    for (size_t i = 0; i < items.size(); ++i) reordered.push_back(items[order.order[i]]);
    risk = order.risk;
    estimate.assign(items.size(), -1);
    std::map<double, std::vector<double>> spread;  // by the error models' temperatures
    for (size_t i = 0; i < poses.size(); ++i) {
      const std::optional<engine::ErrorModel>& model = (*rerank)[reordered[i].file].error_model;
      if (!model) continue;
      auto it = spread.find(model->temperature);
      if (it == spread.end())
        it = spread
                 .emplace(model->temperature,
                          engine::consensus_order(poses, scores, consensus, model->temperature).spread)
                 .first;
      if (it->second[i] >= 0) estimate[i] = model->estimate(it->second[i], reordered[i].score);
    }
    items = std::move(reordered);
  }
  if (rerank && vary_actions > 1 && items.size() > 1) {
    std::vector<int> labels;
    for (const Item& it : items) labels.push_back(engine::action_label(it.value->value("description", "")));
    const std::vector<size_t> order = engine::vary_actions_order(labels, vary_actions);
    auto permute = [&](auto& v) {
      if (v.size() != order.size()) return;
      auto copy = v;
      for (size_t i = 0; i < order.size(); ++i) v[i] = copy[order[i]];
    };
    permute(items);
    permute(risk);
    permute(estimate);
  }
  if (items.size() > static_cast<size_t>(top)) items.resize(static_cast<size_t>(top));
  json out = json::array();
  for (size_t i = 0; i < items.size(); ++i) {
    json x = *items[i].value;
    x["rank"] = i + 1;
    if (!risk.empty()) {
      x.erase("consensus_deg");
      if (risk[i] >= 0) x["consensus_deg"] = risk[i];
      x["error_estimate_deg"] = estimate[i] >= 0 ? json(estimate[i]) : json(nullptr);
    }
    x["database"] = databases[items[i].file];
    x["database_index"] = items[i].file;
    out.push_back(std::move(x));
  }
  return out;
}

}  // namespace

FileRerank file_rerank(const engine::SearchResult& result, const engine::SearcherOptions& options) {
  FileRerank r;
  r.error_model = options.error_model;
  if (!result.poses.empty())
    for (const engine::SnapshotHit& h : result.poses[0].hits) r.poses.push_back(h.pose.value());
  return r;
}

json merge_search_json(const std::vector<json>& per_database, const std::vector<std::string>& databases, int top,
                       const std::vector<FileRerank>* rerank, const engine::ConsensusOptions& consensus,
                       int vary_actions) {
  assert(per_database.size() == databases.size() && !per_database.empty());
  if (per_database.size() == 1) return per_database[0];
  json out = per_database[0];
  if (out.contains("clips_searched")) {
    int searched = 0;
    for (const json& d : per_database) searched += d.at("clips_searched").get<int>();
    out["clips_searched"] = searched;
    // The same words in every database: their counts add up.
    if (out.contains("text_words"))
      for (size_t w = 0; w < out["text_words"].size(); ++w) {
        int described = 0, labelled = 0;
        for (const json& d : per_database) {
          described += d.at("text_words").at(w).at("described").get<int>();
          labelled += d.at("text_words").at(w).at("labelled").get<int>();
        }
        out["text_words"][w]["described"] = described;
        out["text_words"][w]["labelled"] = labelled;
      }
  }
  for (size_t p = 0; p < out.at("poses").size(); ++p) {
    std::vector<const json*> holders;
    double ms = 0;
    for (const json& d : per_database) {
      holders.push_back(&d.at("poses").at(p));
      ms += d.at("poses").at(p).at("milliseconds").get<double>();
    }
    // Only a one-pose query is re-ranked (as engine::Searcher::search does).
    const bool one_pose = out.at("poses").size() == 1 && !out.contains("results");
    out["poses"][p]["results"] =
        merge_lists(holders, databases, top, one_pose ? rerank : nullptr, consensus, vary_actions);
    out["poses"][p]["milliseconds"] = ms;
  }
  if (out.contains("results")) {
    std::vector<const json*> holders;
    double ms = 0;
    for (const json& d : per_database) {
      holders.push_back(&d);
      ms += d.at("milliseconds").get<double>();
    }
    out["results"] = merge_lists(holders, databases, top, nullptr, consensus, 0);
    out["milliseconds"] = ms;
  }
  out["databases"] = databases;
  return out;
}

}  // namespace s2m::app
