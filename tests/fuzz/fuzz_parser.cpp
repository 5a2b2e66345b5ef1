// libFuzzer target: the scene language from bytes to a validated scene, then the canonical
// formatter and a second parse (see properties.hpp for what must hold).
#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "properties.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::string_view text(reinterpret_cast<const char*>(data), size);
    std::string failure = caustica::fuzz::checkParse(text, "fuzz.scene");
    if (!failure.empty()) {
        std::fprintf(stderr, "fuzz_parser: property violated: %s\n", failure.c_str());
        __builtin_trap();
    }
    return 0;
}
