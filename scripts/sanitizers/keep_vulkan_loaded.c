/* Preloaded into sanitizer test runs (scripts/test-sanitizers.sh). The Vulkan loader unloads the
 * lavapipe driver and the validation layer when the last instance is destroyed, so LeakSanitizer,
 * which runs at exit, can no longer name the module of what they left allocated ("<unknown
 * module>") and no suppression can match it. Holding one more reference here keeps them mapped
 * (RTLD_LOCAL: nothing of theirs interposes on the loader's symbols), so lsan.supp can name them. */
#include <dlfcn.h>

__attribute__((constructor)) static void keep_vulkan_loaded(void) {
    dlopen("libvulkan_lvp.so", RTLD_NOW | RTLD_LOCAL);
    dlopen("libVkLayer_khronos_validation.so", RTLD_NOW | RTLD_LOCAL);
}
