#pragma once
// Parts of the program that pull in many shared libraries (OpenCV's image codecs load
// GDAL and about 140 more) live in shared libraries of their own, loaded the first time
// a command needs them, so that every other command starts without them (docs/speed-and-scale.md). Their references to
// our own code resolve against the program that loads them, which exports its symbols (ENABLE_EXPORTS).

#include <string>

namespace s2m::core {

struct SharedLibrary {
  std::string file;        // "libs2m_render.so"
  std::string env;         // a variable naming the one file to load instead ("S2M_RENDER_LIBRARY")
  std::string subfolder;   // its folder in the build tree beside the program's ("viewer")
  std::string build_path;  // where the build put it, tried last
  std::string entry;       // the extern "C" function returning its table of functions
  std::string what;        // what it holds, for the error ("the renderers (OpenCV)")
};

// Loads `lib` (once per process; it stays loaded) and returns what its entry function
// returns: the file $env names when set (that one only), else the first that loads of
// beside the program (its folder, or ../subfolder/ in the build tree) and build_path.
// Throws InputError naming the file, what it holds and every path tried with why it did
// not load.
const void* load_shared_library(const SharedLibrary& lib);

}  // namespace s2m::core
