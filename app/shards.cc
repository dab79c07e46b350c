#include "app/shards.h"

#include <algorithm>
#include <cassert>

namespace s2m::app {

namespace {

using nlohmann::json;

// The lists `key` of every file's answer (`at` picks the object holding it), merged.
json merge_lists(const std::vector<const json*>& holders, const std::vector<std::string>& databases, int top) {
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
  if (items.size() > static_cast<size_t>(top)) items.resize(static_cast<size_t>(top));
  json out = json::array();
  for (size_t i = 0; i < items.size(); ++i) {
    json x = *items[i].value;
    x["rank"] = i + 1;
    x["database"] = databases[items[i].file];
    x["database_index"] = items[i].file;
    out.push_back(std::move(x));
  }
  return out;
}

}  // namespace

json merge_search_json(const std::vector<json>& per_database, const std::vector<std::string>& databases, int top) {
  assert(per_database.size() == databases.size() && !per_database.empty());
  if (per_database.size() == 1) return per_database[0];
  json out = per_database[0];
  if (out.contains("clips_searched")) {
    int searched = 0;
    for (const json& d : per_database) searched += d.at("clips_searched").get<int>();
    out["clips_searched"] = searched;
  }
  for (size_t p = 0; p < out.at("poses").size(); ++p) {
    std::vector<const json*> holders;
    double ms = 0;
    for (const json& d : per_database) {
      holders.push_back(&d.at("poses").at(p));
      ms += d.at("poses").at(p).at("milliseconds").get<double>();
    }
    out["poses"][p]["results"] = merge_lists(holders, databases, top);
    out["poses"][p]["milliseconds"] = ms;
  }
  if (out.contains("results")) {
    std::vector<const json*> holders;
    double ms = 0;
    for (const json& d : per_database) {
      holders.push_back(&d);
      ms += d.at("milliseconds").get<double>();
    }
    out["results"] = merge_lists(holders, databases, top);
    out["milliseconds"] = ms;
  }
  out["databases"] = databases;
  return out;
}

}  // namespace s2m::app
