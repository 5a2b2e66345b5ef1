// Vulkan structs with sType (and pNext) set and every other member zero. Writing
// `VkFoo foo{VK_STRUCTURE_TYPE_FOO}` does the same but trips -Wmissing-field-initializers.
#pragma once

#include <volk.h>

namespace caustica::vk {

template <class T>
T make(VkStructureType type, void* next = nullptr) {
    T value{};
    value.sType = type;
    value.pNext = next;
    return value;
}

}  // namespace caustica::vk
