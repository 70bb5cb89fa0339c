// Embree's ray throughput on the workloads of `runtime/examples/rays.rs`, one thread.
//
// The example dumps its triangles and ray sets (`--dump DIR`, file layout documented there);
// this program loads them into Embree and traces the same rays the same way, so the two
// engines' Mrays/s can be compared set by set and the hit percentages checked against each
// other (they differ only where the engines' triangle tests round differently: Embree's
// default test is not watertight, ours is).
//
// Compiles against Embree 3 (`build.sh`) or, with -DCREX_EMBREE4, Embree 4 (`build4.sh`: no
// stream API there).
//
//   rays_embree DIR SCENE [--sets camera,bounce,random,shadow] [--reps N] [--build-reps N]
//               [--quality high|medium|high,medium] [--robust] [--stream | --packets]
//               [--verbose]
//
// Prints the example's columns (set, rays, seconds, Mrays/s, hit %) for each set, and one
// `SCENE/build` line per build quality. Lines traced on a MEDIUM build are suffixed
// `@medium`; HIGH keeps the example's plain names, as it is the quality compared.

#if defined(CREX_EMBREE4)
#include <embree4/rtcore.h>
#else
#include <embree3/rtcore.h>
#endif

#include <xmmintrin.h>
#include <pmmintrin.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace {

[[noreturn]] void die(const std::string& msg) {
    std::fprintf(stderr, "rays_embree: %s\n", msg.c_str());
    std::exit(1);
}

// One dumped file: a little-endian u64 record count, then `count * k` little-endian f32.
// The machine is little-endian x86-64, so the floats are read as they are.
std::vector<float> load_records(const std::string& path, size_t k, size_t* count) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) die("cannot open " + path);
    const auto size = static_cast<size_t>(in.tellg());
    in.seekg(0);
    uint64_t n = 0;
    if (size < sizeof n || !in.read(reinterpret_cast<char*>(&n), sizeof n))
        die(path + ": no record count");
    // The size check catches a file of another layout (or a truncated dump) before it is
    // misread as triangles or rays.
    if (size != sizeof n + n * k * sizeof(float))
        die(path + ": size does not match its count of " + std::to_string(n) + " records of " +
            std::to_string(k) + " f32");
    std::vector<float> data(n * k);
    if (!in.read(reinterpret_cast<char*>(data.data()), data.size() * sizeof(float)))
        die(path + ": short read");
    *count = n;
    return data;
}

// The example's ray record: origin, unit direction, tmax (traced over 0 < t < tmax).
struct Ray {
    float o[3], d[3], tmax;
};
static_assert(sizeof(Ray) == 7 * sizeof(float), "Ray must match the dumped record");

void on_error(void*, RTCError code, const char* msg) {
    std::fprintf(stderr, "rays_embree: embree error %d: %s\n", static_cast<int>(code), msg);
    std::exit(1);
}

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

// Builds a scene of one triangle geometry over `tris` (9 floats per triangle). The vertices
// are not shared (each triangle has its own three), like the example's triangle list; Embree
// copies them into its own leaf layout anyway, so sharing would not change tracing.
RTCScene build(RTCDevice dev, const std::vector<float>& tris, size_t n, RTCBuildQuality q,
               bool robust) {
    RTCScene scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(scene, q);
    // Static scene: compact off (the default favours speed), robust only when asked, since
    // the issue's anchors use Embree's default (faster, non-watertight) triangle test.
    rtcSetSceneFlags(scene, robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(g, q);
    // Buffers Embree allocates itself get the padding its SIMD vertex loads need.
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3 * n));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), n));
    std::memcpy(v, tris.data(), 9 * n * sizeof(float));
    for (size_t i = 0; i < 3 * n; ++i) idx[i] = static_cast<unsigned>(i);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene);
    return scene;
}

struct Result {
    uint64_t hits;
    double sum;  // distances of the hits, printed nowhere: keeps the work observable
};

// An Embree ray from a compact record, done inside the timed loops as ours prepares its
// per-ray constants there.
inline void set_ray(RTCRay& ray, const Ray& s) {
    ray.org_x = s.o[0];
    ray.org_y = s.o[1];
    ray.org_z = s.o[2];
    // tnear 0 as our 0 < t (whether a bound is inclusive matters only for hits exactly at
    // t = 0 or t = tmax, which these sets do not have: origins are offset off surfaces).
    ray.tnear = 0.0f;
    ray.dir_x = s.d[0];
    ray.dir_y = s.d[1];
    ray.dir_z = s.d[2];
    ray.time = 0.0f;
    ray.tfar = s.tmax;
    ray.mask = ~0u;
    ray.id = 0;
    ray.flags = 0;
}

#if defined(CREX_EMBREE4)
// Embree 4 takes no context and has no stream API. The headers may be older than the library
// (see build4.sh), whose RTCHit can end in fields the headers lack (instance-array ids): the
// record is padded so that the library never writes past it.
struct alignas(16) PaddedRayHit {
    RTCRayHit rh;
    unsigned int spare[8];
};
#endif

// Closest hit of every ray, as the example's `trace_closest`.
Result trace_closest(RTCScene scene, const std::vector<Ray>& rays) {
#if !defined(CREX_EMBREE4)
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
#endif
    Result r{0, 0.0};
    for (const Ray& s : rays) {
#if defined(CREX_EMBREE4)
        PaddedRayHit padded;
        RTCRayHit& rh = padded.rh;
#else
        RTCRayHit rh;
#endif
        set_ray(rh.ray, s);
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
#if defined(CREX_EMBREE4)
        rtcIntersect1(scene, &rh, nullptr);
#else
        rtcIntersect1(scene, &ctx, &rh);
#endif
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
            ++r.hits;
            r.sum += rh.ray.tfar;
        }
    }
    return r;
}

// Occlusion of every segment, as the example's `trace_occluded`: Embree marks an occluded
// ray by setting tfar to -inf.
Result trace_occluded(RTCScene scene, const std::vector<Ray>& rays) {
#if !defined(CREX_EMBREE4)
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
#endif
    Result r{0, 0.0};
    for (const Ray& s : rays) {
        RTCRay ray;
        set_ray(ray, s);
#if defined(CREX_EMBREE4)
        rtcOccluded1(scene, &ray, nullptr);
#else
        rtcOccluded1(scene, &ctx, &ray);
#endif
        if (ray.tfar < 0.0f) ++r.hits;
    }
    return r;
}

#if !defined(CREX_EMBREE4)
// The same through Embree's stream API (rtcIntersect1M / rtcOccluded1M), which lets Embree
// schedule many rays at once, as our stream traversal does: the records are converted
// inside the timed loop, into an array allocated outside it. `coherent` sets the context's
// coherence hint (camera rays).
Result trace_closest_stream(RTCScene scene, const std::vector<Ray>& rays,
                            std::vector<RTCRayHit>& buf, bool coherent) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
                         : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    for (size_t i = 0; i < rays.size(); ++i) {
        set_ray(buf[i].ray, rays[i]);
        buf[i].hit.geomID = RTC_INVALID_GEOMETRY_ID;
        buf[i].hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect1M(scene, &ctx, buf.data(), static_cast<unsigned>(rays.size()),
                   sizeof(RTCRayHit));
    Result r{0, 0.0};
    for (size_t i = 0; i < rays.size(); ++i) {
        if (buf[i].hit.geomID != RTC_INVALID_GEOMETRY_ID) {
            ++r.hits;
            r.sum += buf[i].ray.tfar;
        }
    }
    return r;
}

Result trace_occluded_stream(RTCScene scene, const std::vector<Ray>& rays,
                             std::vector<RTCRayHit>& buf) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    for (size_t i = 0; i < rays.size(); ++i) set_ray(buf[i].ray, rays[i]);
    // The rays are the first member of each RTCRayHit, so the stride walks them.
    rtcOccluded1M(scene, &ctx, &buf[0].ray, static_cast<unsigned>(rays.size()),
                  sizeof(RTCRayHit));
    Result r{0, 0.0};
    for (size_t i = 0; i < rays.size(); ++i)
        if (buf[i].ray.tfar < 0.0f) ++r.hits;
    return r;
}
#endif

// Closest hits through Embree's packet API, rtcIntersect8, on runs of eight consecutive rays
// (the last run masked to its length), as our `Bvh::intersect_coherent` takes them: its beams
// are the counterpart of Embree's packets. `coherent` sets the coherence hint (camera rays).
// Only closest-hit sets are traced this way.
struct alignas(32) PaddedRayHit8 {
    RTCRayHit8 rh;
    // As PaddedRayHit: room for hit fields a newer library may have.
    unsigned int spare[64];
};

Result trace_closest_packets(RTCScene scene, const std::vector<Ray>& rays, bool coherent) {
#if defined(CREX_EMBREE4)
    RTCIntersectArguments args;
    rtcInitIntersectArguments(&args);
    args.flags = coherent ? RTC_RAY_QUERY_FLAG_COHERENT : RTC_RAY_QUERY_FLAG_INCOHERENT;
#else
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT
                         : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
#endif
    Result r{0, 0.0};
    PaddedRayHit8 padded;
    RTCRayHit8& rh = padded.rh;
    alignas(32) int valid[8];
    for (size_t start = 0; start < rays.size(); start += 8) {
        const size_t n = std::min<size_t>(8, rays.size() - start);
        for (size_t k = 0; k < 8; ++k) {
            const Ray& s = rays[start + std::min(k, n - 1)];
            valid[k] = k < n ? -1 : 0;
            rh.ray.org_x[k] = s.o[0];
            rh.ray.org_y[k] = s.o[1];
            rh.ray.org_z[k] = s.o[2];
            rh.ray.tnear[k] = 0.0f;
            rh.ray.dir_x[k] = s.d[0];
            rh.ray.dir_y[k] = s.d[1];
            rh.ray.dir_z[k] = s.d[2];
            rh.ray.time[k] = 0.0f;
            rh.ray.tfar[k] = s.tmax;
            rh.ray.mask[k] = ~0u;
            rh.ray.id[k] = 0;
            rh.ray.flags[k] = 0;
            rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        }
#if defined(CREX_EMBREE4)
        rtcIntersect8(valid, scene, &rh, &args);
#else
        rtcIntersect8(valid, scene, &ctx, &rh);
#endif
        for (size_t k = 0; k < n; ++k) {
            if (rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID) {
                ++r.hits;
                r.sum += rh.ray.tfar[k];
            }
        }
    }
    return r;
}

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    size_t start = 0;
    while (start <= s.size()) {
        size_t end = s.find(',', start);
        if (end == std::string::npos) end = s.size();
        if (end > start) out.push_back(s.substr(start, end - start));
        start = end + 1;
    }
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr,
                     "usage: %s DIR SCENE [--sets camera,bounce,random,shadow] [--reps N] "
                     "[--build-reps N] [--quality high|medium|high,medium] [--robust] "
                     "[--stream | --packets] [--verbose]\n",
                     argv[0]);
        return 2;
    }
    const std::string dir = argv[1], scene_name = argv[2];
    std::vector<std::string> sets{"camera", "bounce", "random", "shadow"};
    std::vector<std::string> qualities{"high"};
    int reps = 5, build_reps = 1;
    bool robust = false, verbose = false, stream = false, packets = false;
    for (int i = 3; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) die(a + " needs a value");
            return argv[++i];
        };
        if (a == "--sets") sets = split(value());
        else if (a == "--reps") reps = std::max(1, std::atoi(value().c_str()));
        else if (a == "--build-reps") build_reps = std::max(1, std::atoi(value().c_str()));
        else if (a == "--quality") qualities = split(value());
        else if (a == "--robust") robust = true;
        else if (a == "--stream") stream = true;
        else if (a == "--packets") packets = true;
        else if (a == "--verbose") verbose = true;
        else die("unknown argument " + a);
    }

    // Embree's documentation asks for flush-to-zero and denormals-are-zero on every thread
    // that traces (its tutorials set them): denormal arithmetic is slow and Embree's
    // precision reasoning assumes it off. This is how Embree is meant to be measured.
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);

    // One thread for building and tracing, so the figures are per core like the example's.
    RTCDevice dev = rtcNewDevice(verbose ? "threads=1,verbose=1" : "threads=1");
    if (!dev) die("rtcNewDevice failed");
    rtcSetDeviceErrorFunction(dev, on_error, nullptr);

    size_t ntri = 0;
    double t0 = now();
    const std::vector<float> tris = load_records(dir + "/" + scene_name + ".tris", 9, &ntri);
    const double loaded = now() - t0;

    std::vector<std::vector<Ray>> rays(sets.size());
    for (size_t s = 0; s < sets.size(); ++s) {
        if (sets[s] != "camera" && sets[s] != "bounce" && sets[s] != "random" &&
            sets[s] != "shadow")
            die("unknown set " + sets[s]);
        size_t n = 0;
        std::vector<float> raw =
            load_records(dir + "/" + scene_name + "." + sets[s] + ".rays", 7, &n);
        rays[s].resize(n);
        std::memcpy(rays[s].data(), raw.data(), raw.size() * sizeof(float));
    }

    std::printf("%-24s %10s %10s %9s %8s\n", "set", "rays", "seconds", "Mrays/s", "hit %");
    for (const std::string& quality : qualities) {
        RTCBuildQuality q;
        if (quality == "high") q = RTC_BUILD_QUALITY_HIGH;
        else if (quality == "medium") q = RTC_BUILD_QUALITY_MEDIUM;
        else die("unknown quality " + quality + " (high or medium)");
        const std::string suffix = quality == "high" ? "" : "@" + quality;

        // Best of `build_reps` builds, each from scratch (a new scene: committing an
        // unchanged scene again would not rebuild). The time covers filling Embree's buffers
        // and the commit, as ours covers converting the triangle list and building.
        RTCScene scene = nullptr;
        double best_build = std::numeric_limits<double>::infinity();
        for (int r = 0; r < build_reps; ++r) {
            if (scene) rtcReleaseScene(scene);
            const double t = now();
            scene = build(dev, tris, ntri, q, robust);
            best_build = std::min(best_build, now() - t);
        }
        // The library's own version: the headers it was compiled against may be older.
        const long version = static_cast<long>(rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_VERSION));
        std::printf("%-24s %10s %10.4f %9s %8s   (%zu triangles; embree %ld.%ld.%ld, quality %s%s; "
                    "loaded in %.2f s)\n",
                    (scene_name + "/build" + suffix).c_str(), "", best_build, "", "", ntri,
                    version / 10000, version / 100 % 100, version % 100, quality.c_str(),
                    robust ? ", robust" : "", loaded);

        for (size_t s = 0; s < sets.size(); ++s) {
            const bool shadow = sets[s] == "shadow";
            double best = std::numeric_limits<double>::infinity();
            Result res{0, 0.0};
            std::vector<RTCRayHit> buf(stream ? rays[s].size() : 0);
            for (int r = 0; r < reps; ++r) {
                const double t = now();
                if (packets && !shadow) {
                    res = trace_closest_packets(scene, rays[s], sets[s] == "camera");
                    best = std::min(best, now() - t);
                    continue;
                }
#if defined(CREX_EMBREE4)
                if (stream) die("--stream: Embree 4 has no stream API");
#else
                if (stream)
                    res = shadow ? trace_occluded_stream(scene, rays[s], buf)
                                 : trace_closest_stream(scene, rays[s], buf, sets[s] == "camera");
                else
#endif
                    res = shadow ? trace_occluded(scene, rays[s]) : trace_closest(scene, rays[s]);
                best = std::min(best, now() - t);
            }
            const double count = static_cast<double>(rays[s].size());
            std::printf("%-24s %10zu %10.4f %9.2f %8.2f\n",
                        (scene_name + "/" + sets[s] + suffix).c_str(), rays[s].size(), best,
                        count / best / 1e6, count > 0 ? 100.0 * res.hits / count : 0.0);
            if (verbose) std::fprintf(stderr, "checksum %s: %.6e\n", sets[s].c_str(), res.sum);
        }
        rtcReleaseScene(scene);
    }
    rtcReleaseDevice(dev);
    return 0;
}
