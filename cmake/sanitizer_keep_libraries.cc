// Linked into the programs of a sanitizer build only (CMake option S2M_SANITIZE):
// dlclose does nothing, so every shared library stays mapped until the process exits.
//
// Why: the Vulkan loader unloads its driver (Mesa lavapipe, and LLVM with it) when the
// instance is destroyed. Memory that only the driver's globals still point to then looks
// leaked to LeakSanitizer, which can no longer scan the unloaded library's data or name
// it: the reports read "<unknown module>" and fail every process that used Vulkan. Kept
// mapped, the driver's globals are scanned as roots like any other library's, and a
// real leak, ours or a driver's, is still reported. The programs export their symbols
// (ENABLE_EXPORTS), so the loader's call binds to this definition.

extern "C" int dlclose(void*) { return 0; }
