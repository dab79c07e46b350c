#include "core/json_text.h"

#include <vector>

#include "core/error.h"

namespace s2m::core {

namespace {

using nlohmann::json;

// One open object or array on the way from the root to the value being read.
struct Frame {
  explicit Frame(bool is_array) : array(is_array) {}
  bool array;
  size_t next = 0;   // array: index of the next element to start
  size_t index = 0;  // array: index of the element being read
  std::string key;   // object: the last key read
};

// "poses[0].strokes[1]"; the innermost array's element is `next` when the failing value
// never started (a number that did not convert emits no event).
std::string path_of(const std::vector<Frame>& stack) {
  std::string p;
  for (size_t i = 0; i < stack.size(); ++i) {
    const Frame& f = stack[i];
    if (f.array)
      p += "[" + std::to_string(i + 1 == stack.size() ? f.next : f.index) + "]";
    else
      p += (p.empty() ? "" : ".") + f.key;
  }
  return p;
}

}  // namespace

json parse_json(std::string_view text, const std::string& file) {
  std::vector<Frame> stack;
  auto start_element = [&stack] {
    if (!stack.empty() && stack.back().array) stack.back().index = stack.back().next++;
  };
  const json::parser_callback_t track = [&](int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        start_element();
        stack.emplace_back(false);
        break;
      case json::parse_event_t::array_start:
        start_element();
        stack.emplace_back(true);
        break;
      case json::parse_event_t::key: stack.back().key = parsed.get<std::string>(); break;
      case json::parse_event_t::value: start_element(); break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end: stack.pop_back(); break;
    }
    return true;
  };
  try {
    return json::parse(text.begin(), text.end(), track);
  } catch (const json::parse_error& e) {
    throw InputError(file, std::string("not valid JSON: ") + e.what());
  } catch (const json::out_of_range& e) {
    // nlohmann's only range error while parsing: "number overflow parsing '1e309'".
    const std::string what = e.what();
    const size_t open = what.find('\''), close = what.rfind('\'');
    const std::string number = open < close ? what.substr(open + 1, close - open - 1) : what;
    const std::string path = path_of(stack);
    throw InputError(file, (path.empty() ? "" : path + ": ") + "the number " + number + " is too large");
  }
}

}  // namespace s2m::core
