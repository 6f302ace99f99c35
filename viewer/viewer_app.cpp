#include "viewer_app.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include "analysis_worker.hpp"
#include "bnr/bnr.hpp"
#include "bnr/io/exr.hpp"
#include "bnr/io/layout.hpp"
#include "compositor.hpp"
#include "exporter.hpp"
#include "exr_source.hpp"
#include "gpu_commands.hpp"
#include "gpu_timer.hpp"
#include "display_images.hpp"
#include "engine.hpp"
#include "live_source.hpp"
#include "readback.hpp"
#include "reconstruction.hpp"
#include "scene.hpp"
#include "swapchain.hpp"
#include "ui_panels.hpp"
#include "vulkan_device.hpp"

namespace bnr::viewer {

using bnr::pt::check;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// One line with the GPU time of each of bnr's passes in the last reconstruction (if measured).
void print_pass_times(const EngineStats& stats) {
    if (stats.pass_times.empty()) return;
    std::printf("bnr passes (GPU ms):");
    for (const bnr::PassTime& p : stats.pass_times) std::printf(" %s %.2f;", p.name.c_str(), p.ms);
    std::printf("\n");
}

void check_imgui_vk(VkResult r) {
    if (r != VK_SUCCESS) std::fprintf(stderr, "imgui vulkan backend: VkResult %d\n", static_cast<int>(r));
}

}  // namespace

void check_inputs(const Options& o) {
    if (o.input.empty()) {
        const auto& names = bnr::pt::scene_names();
        if (std::find(names.begin(), names.end(), o.scene) == names.end()) {
            std::string all;
            for (const std::string& s : names) all += (all.empty() ? "" : ", ") + s;
            throw std::runtime_error("unknown scene '" + o.scene + "' (scenes: " + all + ")");
        }
    } else {
        // The first frame's channels, from the headers only: missing roles are reported here.
        const std::string first = expand_sequence(o.input).front();
        const bnr::io::ExrImage in = bnr::io::read_exr_header(first);
        bnr::io::ExrImage gb;
        std::vector<bnr::io::LayoutFile> files = {{first, bnr::io::FileKind::Input, &in}};
        if (!o.gbuffer.empty()) {
            const std::string gb_first = expand_sequence(o.gbuffer).front();
            gb = bnr::io::read_exr_header(gb_first);
            files.push_back({gb_first, bnr::io::FileKind::GBuffer, &gb});
        }
        bnr::io::LayoutOptions lo;
        lo.overrides = o.channel_overrides;
        if (o.spp <= 0) lo.required.push_back(bnr::io::Role::Spp);
        bnr::io::resolve_layout(files, lo);
    }
    if (!o.reference.empty() && !std::filesystem::exists(o.reference))
        throw bnr::Error(bnr::ErrorCode::IoError, o.reference + ": no such file");
    for (const std::string* out : {&o.screenshot, &o.export_exr}) {
        if (out->empty()) continue;
        std::vector<std::string> ins = {o.reference};
        if (!o.input.empty()) {
            const auto more = expand_sequence(o.input);
            ins.insert(ins.end(), more.begin(), more.end());
        }
        if (!o.gbuffer.empty()) {
            const auto more = expand_sequence(o.gbuffer);
            ins.insert(ins.end(), more.begin(), more.end());
        }
        ins.erase(std::remove(ins.begin(), ins.end(), std::string()), ins.end());
        refuse_input(*out, ins);
    }
}

struct ViewerApp::Impl {
    Options opt;
    GLFWwindow* window = nullptr;
    std::unique_ptr<VulkanDevice> vk;
    VkCommandPool pool = VK_NULL_HANDLE;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    VkSemaphore acquired = VK_NULL_HANDLE;
    std::unique_ptr<Swapchain> swapchain;
    VkDescriptorPool imgui_pool = VK_NULL_HANDLE;
    bool imgui_vulkan = false, imgui_glfw = false;
    std::unique_ptr<Engine> engine;
    std::unique_ptr<DisplayImages> display;
    std::unique_ptr<Compositor> compositor;
    std::unique_ptr<GpuTimer> timer;
    std::unique_ptr<Readback> screen_readback;
    std::vector<std::string> input_files;  // never overwritten by exports

    UiState ui;
    UiTimings timings;
    EngineStats engine_stats;
    AnalysisWorker worker;
    std::optional<AnalysisResult> analysis;
    std::uint64_t analysed_output = 0;  // the output the analysis (running or done) is of
    Clock::time_point analysis_time{};

    // The engine output on display (uploaded to `display`), and the one being uploaded.
    std::shared_ptr<const EngineOutput> shown, uploading;

    // What was recorded into the frame in flight, handled after its fence.
    bool in_flight = false;
    bool view_png_in_flight = false, screen_in_flight = false;

    // What the canvas shows; it is redrawn only when this changes.
    struct CompositeKey {
        ViewState view;
        std::uint64_t output = 0;
        VkExtent2D extent{};
        bool operator==(const CompositeKey& o) const {
            return view == o.view && output == o.output && extent.width == o.extent.width && extent.height == o.extent.height;
        }
    };
    std::optional<CompositeKey> composited;

    bool swapchain_dirty = false;
    bool quit = false;
    int exit_code = 0;
    bool dragging_divider = false, panning = false;
    // Key presses since the last frame. ImGui 1.86's GLFW backend only keeps the current key state,
    // so a press and release within one (slow) frame would be lost; GLFW calls this callback for
    // every press, before ImGui's own (which it chains to).
    struct KeyPress {
        int key, mods;
    };
    std::vector<KeyPress> key_presses;

    // Automation (--frames K ...).
    bool automation = false;
    int settle = 0;
    bool automation_shot_recorded = false;
    // --sigma0-change: when the change was made, and whether its reconstruction has been shown.
    bool sigma_change_started = false, sigma_change_shown = false;
    Clock::time_point sigma_change_time;

    Clock::time_point last_frame = Clock::now(), fps_print_time = Clock::now();
    int fps_frames = 0;
    double fps_accum_ms = 0;
    // The cost of a frame without the idle wait for events: from the events to the frame's fence.
    Clock::time_point work_start = Clock::now();
    double work_accum_ms = 0, draw_accum_ms = 0;
    int work_frames = 0;

    explicit Impl(const Options& o);
    ~Impl();
    void init_imgui();
    std::unique_ptr<FrameSource> make_source(const UploadContext& upload) const;
    void frame();
    void after_fence();
    void handle_canvas_input();
    void fit_view();
    void record(std::uint32_t image_index);
    void check_automation();
    void finish_automation();
    PixelProbe probe_at(float sx, float sy) const;
    EngineSettings engine_settings() const {
        return {ui.settings, ui.mask, ui.mask_offset_per_frame, ui.frames_per_display, ui.emission_inputs};
    }
};

ViewerApp::Impl::Impl(const Options& o) : opt(o) {
    glfwSetErrorCallback([](int code, const char* msg) { std::fprintf(stderr, "glfw: error %d: %s\n", code, msg); });
    if (!glfwInit()) throw std::runtime_error("cannot initialise GLFW (no display? run under xvfb-run -a for a virtual one)");
    if (!glfwVulkanSupported()) throw std::runtime_error("GLFW finds no Vulkan loader");
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    window = glfwCreateWindow(opt.window_width, opt.window_height, "bnr viewer", nullptr, nullptr);
    if (!window) throw std::runtime_error("cannot create a window");
    glfwSetWindowUserPointer(window, this);
    glfwSetKeyCallback(window, [](GLFWwindow* w, int key, int, int action, int mods) {
        if (action == GLFW_PRESS) static_cast<Impl*>(glfwGetWindowUserPointer(w))->key_presses.push_back({key, mods});
    });
    vk = std::make_unique<VulkanDevice>(window, opt.validation, opt.device);

    VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    cpci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cpci.queueFamilyIndex = vk->queue_family;
    check(vkCreateCommandPool(vk->device, &cpci, nullptr, &pool), "vkCreateCommandPool");
    VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cbai.commandPool = pool;
    cbai.commandBufferCount = 1;
    check(vkAllocateCommandBuffers(vk->device, &cbai, &cmd), "vkAllocateCommandBuffers");
    VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    fci.flags = VK_FENCE_CREATE_SIGNALED_BIT;
    check(vkCreateFence(vk->device, &fci, nullptr, &fence), "vkCreateFence");
    VkSemaphoreCreateInfo sci{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
    check(vkCreateSemaphore(vk->device, &sci, nullptr, &acquired), "vkCreateSemaphore");

    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(window, &fbw, &fbh);
    swapchain = std::make_unique<Swapchain>(*vk, static_cast<std::uint32_t>(fbw), static_cast<std::uint32_t>(fbh), opt.vsync);
    init_imgui();

    ui.settings = opt.settings;
    ui.mask = ui.mask_edit = MaskChoice{opt.mask_size, opt.mask_seed};
    ui.mask_offset_per_frame = opt.mask_offset_per_frame;
    ui.emission_inputs = opt.emission_inputs;
    ui.view = opt.view;
    ui.show_ui = !opt.hide_ui;
    ui.show_spectrum = opt.show_spectrum;

    engine = std::make_unique<Engine>(vk->instance, vk->physical, vk->queue_family, vk->timestamp_period_ns,
                                      [this](const UploadContext& u) { return make_source(u); }, engine_settings());
    engine->set_on_publish([] { glfwPostEmptyEvent(); });  // thread-safe: ends the UI's wait for events
    input_files = engine->with_source([](FrameSource& s) { return s.input_paths(); });
    if (opt.frames > 0) {
        automation = true;
        engine->with_source([&](FrameSource& s) { s.start_automation(opt.frames); });
        engine->wake();
    }
    display = std::make_unique<DisplayImages>(vk->ref(), engine->width(), engine->height());
    display->initialise(vk->queue, pool);
    compositor = std::make_unique<Compositor>(vk->ref(), swapchain->format());
    compositor->resize(swapchain->extent());
    compositor->set_inputs({display->image(DisplayImages::kMc).view, display->image(DisplayImages::kOurs).view,
                            display->image(DisplayImages::kRef).view, display->image(DisplayImages::kMean).view,
                            display->image(DisplayImages::kVar).view, engine->width(), engine->height(), false});
    timer = std::make_unique<GpuTimer>(vk->device, vk->timestamp_period_ns, 4);
    if (ui.view.zoom <= 0) {
        fit_view();
    } else {
        const float cx = opt.center_x >= 0 ? opt.center_x : 0.5f * static_cast<float>(engine->width());
        const float cy = opt.center_y >= 0 ? opt.center_y : 0.5f * static_cast<float>(engine->height());
        ui.view.pan_x = std::round(0.5f * static_cast<float>(swapchain->extent().width) - cx * ui.view.zoom);
        ui.view.pan_y = std::round(0.5f * static_cast<float>(swapchain->extent().height) - cy * ui.view.zoom);
    }
}

std::unique_ptr<FrameSource> ViewerApp::Impl::make_source(const UploadContext& upload) const {
    if (opt.input.empty()) {
        LiveConfig lc;
        lc.tracer.scene = opt.scene;
        lc.tracer.sampler = bnr::pt::parse_sampler(opt.sampler);
        lc.tracer.width = lc.tracer.height = opt.size;
        lc.tracer.seed = opt.seed;
        lc.tracer.max_depth = opt.max_depth;
        lc.target_frames = opt.target_frames;
        lc.paused = opt.start_paused;
        lc.reference_file = opt.reference;
        lc.reference_cache = opt.reference_cache;
        lc.reference_spp = opt.reference_spp;
        lc.render_reference = opt.render_reference;
        return std::make_unique<LiveSource>(upload, lc);
    }
    ExrConfig ec;
    ec.input = opt.input;
    ec.gbuffer = opt.gbuffer;
    ec.reference = opt.reference;
    ec.spp = opt.spp;
    ec.overrides = opt.channel_overrides;
    return std::make_unique<ExrSource>(upload, ec);
}

void ViewerApp::Impl::init_imgui() {
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the working folder
    ImGui::StyleColorsDark();
    imgui_glfw = ImGui_ImplGlfw_InitForVulkan(window, true);
    VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 16};
    VkDescriptorPoolCreateInfo dpci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dpci.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    dpci.maxSets = 16;
    dpci.poolSizeCount = 1;
    dpci.pPoolSizes = &size;
    check(vkCreateDescriptorPool(vk->device, &dpci, nullptr, &imgui_pool), "vkCreateDescriptorPool");
    ImGui_ImplVulkan_InitInfo info{};
    info.Instance = vk->instance;
    info.PhysicalDevice = vk->physical;
    info.Device = vk->device;
    info.QueueFamily = vk->queue_family;
    info.Queue = vk->queue;
    info.DescriptorPool = imgui_pool;
    info.MinImageCount = swapchain->min_image_count();
    info.ImageCount = swapchain->image_count();
    info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
    info.CheckVkResultFn = check_imgui_vk;
    if (!ImGui_ImplVulkan_Init(&info, swapchain->render_pass())) throw std::runtime_error("ImGui_ImplVulkan_Init failed");
    imgui_vulkan = true;
    submit_and_wait(vk->device, vk->queue, pool, [](VkCommandBuffer c) { ImGui_ImplVulkan_CreateFontsTexture(c); });
    ImGui_ImplVulkan_DestroyFontUploadObjects();
}

ViewerApp::Impl::~Impl() {
    engine.reset();  // joins the worker, then its device goes
    if (vk && vk->device) wait_queue_idle_noexcept(vk->device, vk->queue, "the last frame");
    display.reset();
    compositor.reset();
    timer.reset();
    screen_readback.reset();
    if (imgui_vulkan) ImGui_ImplVulkan_Shutdown();
    if (imgui_glfw) ImGui_ImplGlfw_Shutdown();
    if (ImGui::GetCurrentContext()) ImGui::DestroyContext();
    if (vk) {
        if (imgui_pool) vkDestroyDescriptorPool(vk->device, imgui_pool, nullptr);
        swapchain.reset();
        if (acquired) vkDestroySemaphore(vk->device, acquired, nullptr);
        if (fence) vkDestroyFence(vk->device, fence, nullptr);
        if (pool) vkDestroyCommandPool(vk->device, pool, nullptr);
        vk.reset();
    }
    if (window) glfwDestroyWindow(window);
    glfwTerminate();
}

void ViewerApp::Impl::fit_view() {
    const float cw = static_cast<float>(swapchain->extent().width);
    const float ch = static_cast<float>(swapchain->extent().height);
    const float w = static_cast<float>(engine->width()), h = static_cast<float>(engine->height());
    float z = std::min(cw / w, ch / h);
    if (z >= 1.0f) z = std::floor(z);  // whole screen pixels per image pixel: no resampling artefacts
    ui.view.zoom = z;
    ui.view.pan_x = std::round(0.5f * (cw - w * z));
    ui.view.pan_y = std::round(0.5f * (ch - h * z));
}

PixelProbe ViewerApp::Impl::probe_at(float sx, float sy) const {
    PixelProbe p;
    if (!shown) return p;
    const EngineOutput& o = *shown;
    const float qx = (sx - ui.view.pan_x) / ui.view.zoom, qy = (sy - ui.view.pan_y) / ui.view.zoom;
    if (qx < 0 || qy < 0 || qx >= static_cast<float>(o.mc.width) || qy >= static_cast<float>(o.mc.height)) return p;
    p.valid = true;
    p.x = static_cast<int>(qx);
    p.y = static_cast<int>(qy);
    for (int c = 0; c < 4; ++c) {
        p.mc[c] = o.mc.at(p.x, p.y, c);
        p.ours[c] = o.ours.at(p.x, p.y, c);
        p.mean[c] = o.mean.at(p.x, p.y, c);
        p.variance[c] = o.variance.at(p.x, p.y, c);
        if (o.has_reference) p.reference[c] = o.reference.at(p.x, p.y, c);
    }
    p.has_reference = o.has_reference;
    return p;
}

void ViewerApp::Impl::handle_canvas_input() {
    ImGuiIO& io = ImGui::GetIO();
    ViewState& v = ui.view;
    const float cw = static_cast<float>(swapchain->extent().width);
    const ImVec2 m = io.MousePos;
    const bool mouse_valid = m.x > -1e30f && m.y > -1e30f;
    if (!io.WantCaptureMouse && mouse_valid) {
        const bool near_divider = v.split && std::abs(m.x - v.divider * cw) < 6.0f;
        if (near_divider || dragging_divider) ImGui::SetMouseCursor(ImGuiMouseCursor_ResizeEW);
        if (ImGui::IsMouseClicked(0)) {
            dragging_divider = near_divider;
            panning = !near_divider;
        }
        if (io.MouseWheel != 0) {
            const float old_zoom = v.zoom;
            const float z = std::clamp(old_zoom * std::exp2(io.MouseWheel * 0.5f), 1.0f / 16.0f, 256.0f);
            // Keep the image point under the cursor fixed.
            v.pan_x = m.x - (m.x - v.pan_x) * (z / old_zoom);
            v.pan_y = m.y - (m.y - v.pan_y) * (z / old_zoom);
            v.zoom = z;
        }
        // (Not in automation: the virtual display's cursor sits in the middle of every screenshot.)
        if (!ImGui::IsMouseDown(0) && ui.show_ui && !automation) draw_pixel_probe(probe_at(m.x, m.y));
    }
    if (ImGui::IsMouseDown(0)) {
        if (dragging_divider) v.divider = std::clamp(m.x / cw, 0.0f, 1.0f);
        else if (panning) {
            v.pan_x += io.MouseDelta.x;
            v.pan_y += io.MouseDelta.y;
        }
    } else {
        dragging_divider = panning = false;
    }
    std::vector<KeyPress> keys;
    keys.swap(key_presses);
    if (io.WantCaptureKeyboard) return;  // typing into a field
    for (const KeyPress& k : keys) {
        switch (k.key) {
            case GLFW_KEY_SPACE: engine->with_source([](FrameSource& s) { s.toggle_pause(); }); break;
            case GLFW_KEY_R: engine->with_source([](FrameSource& s) { s.reset(); }); break;
            case GLFW_KEY_P: ui.request_png = true; break;
            case GLFW_KEY_E: ui.request_exr = true; break;
            case GLFW_KEY_H: ui.show_ui = !ui.show_ui; break;
            case GLFW_KEY_F: ui.request_fit = true; break;
            case GLFW_KEY_S: v.split = !v.split; break;
            case GLFW_KEY_ESCAPE:
            case GLFW_KEY_Q: glfwSetWindowShouldClose(window, 1); break;
            default:
                if (k.key >= GLFW_KEY_1 && k.key < GLFW_KEY_1 + kViewCount)
                    ((k.mods & GLFW_MOD_SHIFT) && v.split ? v.right : v.left) = static_cast<View>(k.key - GLFW_KEY_1);
        }
    }
    engine->wake();
}

// Results of the frame that just finished.
void ViewerApp::Impl::after_fence() {
    if (!in_flight) return;
    in_flight = false;
    timer->collect();
    timings.upload_ms = timer->duration_ms(0);
    timings.composite_ms = timer->duration_ms(1);
    timings.present_ms = timer->duration_ms(2);
    if (uploading) shown = std::move(uploading);
    if (sigma_change_started && !sigma_change_shown && shown && shown->settings.sigma0 == opt.sigma0_change) {
        sigma_change_shown = true;
        std::printf("sigma0 change on screen after %.0f ms (%ux%u, N = %g, bnr %.1f ms on the GPU)\n",
                    std::chrono::duration<double, std::milli>(Clock::now() - sigma_change_time).count(), engine->width(),
                    engine->height(), shown->spp, engine->stats().bnr_ms);
        print_pass_times(engine->stats());
        if (opt.exit_after) quit = true;
    }
    if (view_png_in_flight) {
        // The view without the UI (that frame was drawn without it).
        view_png_in_flight = false;
        try {
            const std::string stem = "bnr_view_" + (shown ? shown->file_stem : std::string("empty"));
            const std::string path = unique_output_path(opt.export_dir, stem, "png", input_files);
            write_rgba8_png(path, screen_readback->width(), screen_readback->height(), screen_readback->slot_data(0), swapchain->bgra());
            ui.message = "wrote " + path;
        } catch (const std::exception& e) {
            ui.message = std::string("PNG export failed: ") + e.what();
        }
    }
    if (screen_in_flight) {
        screen_in_flight = false;
        write_rgba8_png(opt.screenshot, screen_readback->width(), screen_readback->height(), screen_readback->slot_data(0),
                        swapchain->bgra());
        std::printf("screenshot: %s (%ux%u)\n", opt.screenshot.c_str(), screen_readback->width(), screen_readback->height());
        finish_automation();
    }
}

void ViewerApp::Impl::finish_automation() {
    if (!opt.export_exr.empty() && shown) {
        write_reconstruction_exr(opt.export_exr, shown->ours, &shown->mean, &shown->variance);
        std::printf("exported: %s\n", opt.export_exr.c_str());
    }
    if (shown) std::printf("automation: %s, %s\n", shown->description.c_str(), ui.view.split ? "split" : view_name(ui.view.left));
    print_pass_times(engine->stats());
    if (opt.sigma0_change > 0 && !sigma_change_started) {
        // The latency of live tuning: from the change (as a slider would make it) to the frame that
        // shows its reconstruction having been presented (after_fence).
        std::printf("sigma0 change: %g -> %g\n", ui.settings.sigma0, opt.sigma0_change);
        ui.settings.sigma0 = opt.sigma0_change;
        sigma_change_started = true;
        sigma_change_time = Clock::now();
        engine->set_settings(engine_settings());
        engine->wake();
        return;
    }
    if (opt.exit_after) quit = true;
}

void ViewerApp::Impl::check_automation() {
    if (!automation || automation_shot_recorded) return;
    const std::shared_ptr<const EngineOutput> latest = engine->latest();
    const bool engine_ok = engine->settled() && engine->automation_done() && latest && shown && shown->id == latest->id;
    const bool analysis_ok = !latest || !latest->has_reference || (analysed_output == latest->id && !worker.busy() && analysis);
    settle = engine_ok && analysis_ok ? settle + 1 : 0;
    const EngineStats st = engine->stats();
    if (!st.error.empty() && engine->settled()) throw std::runtime_error("automation: " + st.error);
}

void ViewerApp::Impl::frame() {
    wait_for_fence(vk->device, fence, "the last frame");
    const bool measured = in_flight;
    after_fence();
    if (measured) {
        work_accum_ms += std::chrono::duration<double, std::milli>(Clock::now() - work_start).count();
        draw_accum_ms += timings.composite_ms;
        ++work_frames;
    }
    if (quit) return;

    if (auto r = worker.poll()) analysis = std::move(r);
    const std::shared_ptr<const EngineOutput> latest = engine->latest();
    const bool news = latest && (!shown || latest->id != shown->id);
    // Nothing new to show: draw only on input, on the engine's next output (set_on_publish) or 20 times
    // a second (the statistics). While the engine works, redrawing the same picture would only take
    // the CPU from it on a CPU device (it doubled bnr's time in the viewer on lavapipe); an
    // automation run keeps drawing once the engine has settled, to count its settled frames.
    const bool engine_busy = !engine->settled();
    const bool idle = !news && !worker.busy() && (engine_busy || !automation) && !ui.request_png && !ui.request_exr;
    if (idle) glfwWaitEventsTimeout(0.05);
    else glfwPollEvents();
    work_start = Clock::now();

    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(window, &fbw, &fbh);
    if (fbw == 0 || fbh == 0) {  // minimised: nothing to draw
        glfwWaitEventsTimeout(0.1);
        return;
    }
    const auto w = static_cast<std::uint32_t>(fbw), h = static_cast<std::uint32_t>(fbh);
    if (swapchain_dirty || w != swapchain->extent().width || h != swapchain->extent().height) {
        wait_queue_idle(vk->device, vk->queue, "the frames before a window resize");
        swapchain->recreate(w, h);
        ImGui_ImplVulkan_SetMinImageCount(swapchain->min_image_count());
        compositor->resize(swapchain->extent());
        composited.reset();
        screen_readback.reset();
        swapchain_dirty = false;
    }

    // Analysis of the output on display, at most once a second while it changes.
    if (shown && shown->has_reference && shown->id != analysed_output && !worker.busy() &&
        (seconds_since(analysis_time) >= 1.0 || engine->settled())) {
        worker.start({shown->mc, shown->ours, shown->reference, shown->spp});
        analysed_output = shown->id;
        analysis_time = Clock::now();
    }
    if (shown && !shown->has_reference) analysis.reset();

    // UI.
    ImGui_ImplVulkan_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    engine_stats = engine->stats();
    const bool has_reference = shown && shown->has_reference;
    if (ui.show_ui) {
        // While the engine holds the source for a long step (building a tracer, loading a file), the
        // panel shows without the source's controls rather than the UI waiting.
        if (!engine->try_with_source([&](FrameSource& s) { draw_control_panel(ui, &s, vk->name); }))
            draw_control_panel(ui, nullptr, vk->name);
        engine->wake();
        draw_overlay(ui, shown ? shown->description : std::string("starting"), timings, engine_stats, analysis ? &*analysis : nullptr,
                     has_reference, VulkanDevice::validation_messages(), opt.validation);
        draw_spectrum_panel(ui, analysis ? &*analysis : nullptr, has_reference);
    }
    handle_canvas_input();
    if (ui.request_fit) {
        ui.request_fit = false;
        fit_view();
    }
    ImGui::Render();
    engine->set_settings(engine_settings());
    if (ui.request_exr) {
        ui.request_exr = false;
        try {
            if (!shown) throw std::runtime_error("nothing reconstructed yet");
            const std::string path = unique_output_path(opt.export_dir, "bnr_" + shown->file_stem, "exr", input_files);
            write_reconstruction_exr(path, shown->ours, &shown->mean, &shown->variance);
            ui.message = "wrote " + path;
        } catch (const std::exception& e) {
            ui.message = std::string("EXR export failed: ") + e.what();
        }
    }

    check_automation();

    std::uint32_t index = 0;
    const VkResult acq = vkAcquireNextImageKHR(vk->device, swapchain->handle(),
                                               static_cast<std::uint64_t>(device_timeout_seconds() * 1e9), acquired,
                                               VK_NULL_HANDLE, &index);
    if (acq == VK_TIMEOUT || acq == VK_NOT_READY) exit_on_hung_device("presenting (no swapchain image came)");
    if (acq == VK_ERROR_OUT_OF_DATE_KHR) {
        swapchain_dirty = true;
        return;
    }
    if (acq != VK_SUBOPTIMAL_KHR) check(acq, "vkAcquireNextImageKHR");
    check(vkResetFences(vk->device, 1, &fence), "vkResetFences");
    if (news) uploading = latest;
    record(index);

    VkPipelineStageFlags wait_stage = VK_PIPELINE_STAGE_TRANSFER_BIT;  // the canvas copy is the first write to the image
    VkSemaphore done = swapchain->render_finished(index);
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.waitSemaphoreCount = 1;
    si.pWaitSemaphores = &acquired;
    si.pWaitDstStageMask = &wait_stage;
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd;
    si.signalSemaphoreCount = 1;
    si.pSignalSemaphores = &done;
    check(vkQueueSubmit(vk->queue, 1, &si, fence), "vkQueueSubmit");
    in_flight = true;
    VkSwapchainKHR sc = swapchain->handle();
    VkPresentInfoKHR pi{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
    pi.waitSemaphoreCount = 1;
    pi.pWaitSemaphores = &done;
    pi.swapchainCount = 1;
    pi.pSwapchains = &sc;
    pi.pImageIndices = &index;
    const VkResult pr = vkQueuePresentKHR(vk->queue, &pi);
    if (pr == VK_ERROR_OUT_OF_DATE_KHR || pr == VK_SUBOPTIMAL_KHR) swapchain_dirty = true;
    else check(pr, "vkQueuePresentKHR");

    // Frame rate: wall clock between presents.
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - last_frame).count();
    last_frame = Clock::now();
    timings.frame_ms = timings.frame_ms == 0 ? ms : 0.9 * timings.frame_ms + 0.1 * ms;
    ++fps_frames;
    fps_accum_ms += ms;
    if (opt.print_fps && seconds_since(fps_print_time) >= 1.0) {
        const double work = work_frames ? work_accum_ms / work_frames : 0.0, draw = work_frames ? draw_accum_ms / work_frames : 0.0;
        std::printf("ui: %.1f fps (%.1f ms/frame; work %.1f ms/frame = %.0f fps possible, GPU view + UI %.1f ms)  engine: N %g, "
                    "%d spp in %.0f ms (trace %.1f ms, bnr %.1f ms), %llu reconstructions%s\n",
                    1000.0 * fps_frames / fps_accum_ms, fps_accum_ms / fps_frames, work, work > 0 ? 1000.0 / work : 0.0, draw,
                    shown ? shown->spp : 0.0f, engine_stats.traced_frames, engine_stats.batch_ms, engine_stats.trace_ms,
                    engine_stats.bnr_ms, engine_stats.reconstructions, engine->settled() ? ", idle" : "");
        print_pass_times(engine_stats);
        std::fflush(stdout);
        fps_frames = 0;
        fps_accum_ms = 0;
        work_frames = 0;
        work_accum_ms = draw_accum_ms = 0;
        fps_print_time = Clock::now();
    }
}

void ViewerApp::Impl::record(std::uint32_t index) {
    check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(cmd, &begin), "vkBeginCommandBuffer");
    full_barrier(cmd);
    timer->record_reset(cmd);
    timer->record_mark(cmd, 0);

    // 1. A new engine output: upload it.
    if (uploading) {
        display->record_upload(cmd, *uploading);
        compositor->set_inputs({display->image(DisplayImages::kMc).view, display->image(DisplayImages::kOurs).view,
                                display->image(DisplayImages::kRef).view, display->image(DisplayImages::kMean).view,
                                display->image(DisplayImages::kVar).view, engine->width(), engine->height(),
                                uploading->has_reference});
    }
    timer->record_mark(cmd, 1);

    // 2. The canvas and the UI over it. A PNG of the view is this frame without the UI.
    const bool due = automation && !automation_shot_recorded && settle >= 2;
    if (due && opt.screenshot.empty()) {
        // Nothing to capture: the automation step is the EXR export (or just running K frames).
        automation_shot_recorded = true;
        finish_automation();
    }
    const bool shot = due && !opt.screenshot.empty();
    bool view_png = false;
    if (ui.request_png) {
        ui.request_png = false;
        if (swapchain->can_read_back()) view_png = true;
        else ui.message = "PNG export: this swapchain cannot be read back";
    }
    const VkImage target = swapchain->image(index);
    const VkExtent2D ext = swapchain->extent();
    const std::shared_ptr<const EngineOutput>& content = uploading ? uploading : shown;
    const CompositeKey key{ui.view, content ? content->id : 0, ext};
    if (!composited || !(*composited == key)) {
        compositor->record(cmd, ui.view, content != nullptr);
        composited = key;
    }
    compositor->record_copy(cmd, target);
    VkRenderPassBeginInfo rpbi{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
    rpbi.renderPass = swapchain->render_pass();
    rpbi.framebuffer = swapchain->framebuffer(index);
    rpbi.renderArea.extent = ext;
    vkCmdBeginRenderPass(cmd, &rpbi, VK_SUBPASS_CONTENTS_INLINE);
    if (ui.show_ui && !view_png) ImGui_ImplVulkan_RenderDrawData(ImGui::GetDrawData(), cmd);
    vkCmdEndRenderPass(cmd);
    timer->record_mark(cmd, 2);

    // 3. Read-backs of the swapchain image (screenshot, PNG export).
    if ((shot || view_png) && swapchain->can_read_back()) {
        if (!screen_readback) screen_readback = std::make_unique<Readback>(vk->ref(), ext.width, ext.height, 4, 1);
        image_barrier(cmd, target, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                      VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                      VK_ACCESS_TRANSFER_READ_BIT);
        screen_readback->record_copy(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, 0);
        image_barrier(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                      VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
        Readback::record_finish(cmd);
        view_png_in_flight = view_png;
    }
    if (shot) {
        if (!swapchain->can_read_back()) throw std::runtime_error("--screenshot: this swapchain cannot be read back");
        screen_in_flight = true;
        automation_shot_recorded = true;
    }
    timer->record_mark(cmd, 3);
    check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
}

ViewerApp::ViewerApp(const Options& options) : impl_(std::make_unique<Impl>(options)) {}
ViewerApp::~ViewerApp() = default;

int ViewerApp::run() {
    Impl& a = *impl_;
    while (!a.quit && !glfwWindowShouldClose(a.window)) a.frame();
    wait_queue_idle(a.vk->device, a.vk->queue, "the last frame");
    a.after_fence();
    a.engine.reset();  // its messages count too
    if (a.opt.validation) {
        const int n = VulkanDevice::validation_messages();
        std::printf("validation messages: %d\n", n);
        if (n > 0) return 3;
    }
    return 0;
}

}  // namespace bnr::viewer
