// libFuzzer target: the scene parser (proto/src/scene.cpp) — text, then `--set` fragments
// merged over it, validation, field locations and the text round trip.
//
// Input: the scene file's text, then up to 4 `--set` fragments, separated by NUL bytes.
// Expected outcomes: a scene, or lbmlsm::Error. Anything else is a finding: a sanitizer report,
// any other exception type (std::terminate), or a scene whose printed text does not parse back
// to the same scene (what `lbmlsm check` prints and what a checkpoint stores).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "lbmlsm/common/scene.hpp"

namespace {

void require(bool ok) {
  if (!ok) std::abort();  // a finding: the round-trip invariant broke
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> parts;
  std::size_t begin = 0;
  while (parts.size() < 5) {
    const std::size_t end = input.find('\0', begin);
    parts.push_back(input.substr(begin, end == std::string::npos ? std::string::npos : end - begin));
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  const std::vector<std::string> fragments(parts.begin() + 1, parts.end());
  lbmlsm::LoadedScene scene;
  try {
    scene = lbmlsm::parse_scene(parts[0], "fuzz.textproto", fragments);
  } catch (const lbmlsm::Error&) {
    return 0;  // refused with a message: expected
  }
  // Locations of written, defaulted, nested and unknown paths never fail.
  for (const std::vector<std::string>& path :
       std::vector<std::vector<std::string>>{{"steps"}, {"shell", "thickness"}, {"shell", "center", "x"},
                                             {"fluid", "density"}, {"no_such_field"},
                                             {"steps", "not_a_message"}, {}}) {
    (void)scene.location_of(path);
  }
  try {
    lbmlsm::validate_scene(scene);
  } catch (const lbmlsm::Error&) {
  }
  // What `check` prints and a checkpoint stores parses back to the same scene.
  const std::string text = lbmlsm::scene_to_text(scene.scenario());
  lbmlsm::LoadedScene again;
  try {
    again = lbmlsm::parse_scene(text, "printed.textproto");
  } catch (const lbmlsm::Error&) {
    require(false);
  }
  require(lbmlsm::scene_to_text(again.scenario()) == text);
  return 0;
}
