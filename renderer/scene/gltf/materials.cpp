#include "scene/gltf/materials.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/text.h"
#include "scene/gltf/common.h"
#include "scene/gltf/subsurface.h"

namespace showroom::scene::gltf {

namespace {
double ext_number(const tinygltf::ExtensionMap& ext, const char* name, const char* key, double fallback) {
  auto it = ext.find(name);
  if (it == ext.end() || !it->second.IsObject() || !it->second.Has(key)) return fallback;
  const auto& v = it->second.Get(key);
  return v.IsNumber() ? v.GetNumberAsDouble() : fallback;
}

TextureRef texture_ref(const tinygltf::Model& m, int texture, int texcoord, const tinygltf::ExtensionMap& ext,
                       const std::string& who, std::vector<std::string>& warnings) {
  TextureRef ref;
  if (texture < 0) return ref;
  if (size_t(texture) >= m.textures.size())
    throw invalid_scene(who + " names textures[" + std::to_string(texture) + "], but the asset has " +
                        std::to_string(m.textures.size()));
  const auto& t = m.textures[texture];
  if (t.source < 0) {
    warnings.push_back(idx("textures", texture) + " has no PNG/JPEG source; the slot is left empty");
    return ref;
  }
  if (size_t(t.source) >= m.images.size())
    throw invalid_scene(idx("textures", texture) + " names images[" + std::to_string(t.source) + "], which does not exist");
  if (t.sampler >= 0 && size_t(t.sampler) >= m.samplers.size())
    throw invalid_scene(idx("textures", texture) + " names samplers[" + std::to_string(t.sampler) + "], which does not exist");
  ref.image = t.source;
  ref.sampler = t.sampler;
  ref.texcoord = texcoord;
  auto it = ext.find("KHR_texture_transform");
  if (it != ext.end() && it->second.IsObject()) {
    const auto& tt = it->second;
    glm::vec2 offset(0.0f), scale(1.0f);
    float rotation = 0.0f;
    auto vec2 = [&](const char* key, glm::vec2& out) {
      if (tt.Has(key) && tt.Get(key).IsArray() && tt.Get(key).ArrayLen() == 2)
        out = glm::vec2(tt.Get(key).Get(0).GetNumberAsDouble(), tt.Get(key).Get(1).GetNumberAsDouble());
    };
    vec2("offset", offset);
    vec2("scale", scale);
    if (tt.Has("rotation") && tt.Get("rotation").IsNumber()) rotation = float(tt.Get("rotation").GetNumberAsDouble());
    if (tt.Has("texCoord") && tt.Get("texCoord").IsInt()) ref.texcoord = tt.Get("texCoord").GetNumberAsInt();
    if (!finite(offset) || !finite(scale) || !std::isfinite(rotation))
      throw invalid_scene(who + ".extensions.KHR_texture_transform has NaN or Inf");
    // translation * rotation * scale, column-major as the extension's GLSL writes it.
    glm::mat3 T(1, 0, 0, 0, 1, 0, offset.x, offset.y, 1);
    glm::mat3 R(std::cos(rotation), std::sin(rotation), 0, -std::sin(rotation), std::cos(rotation), 0, 0, 0, 1);
    glm::mat3 S(scale.x, 0, 0, 0, scale.y, 0, 0, 0, 1);
    ref.transform = T * R * S;
  }
  if (ref.texcoord < 0 || ref.texcoord > 1) {
    warnings.push_back(who + " uses TEXCOORD_" + std::to_string(ref.texcoord) + "; showroomd reads sets 0 and 1, using 0");
    ref.texcoord = 0;
  }
  return ref;
}
}  // namespace

namespace {
// A textureInfo inside an extension object (tinygltf leaves extensions as Values).
TextureRef ext_texture(const tinygltf::Model& m, const tinygltf::Value& ext, const char* key, const std::string& who,
                       std::vector<std::string>& warnings, float* scale = nullptr) {
  if (!ext.Has(key) || !ext.Get(key).IsObject()) return {};
  const auto& t = ext.Get(key);
  int index = t.Has("index") && t.Get("index").IsInt() ? t.Get("index").GetNumberAsInt() : -1;
  int texcoord = t.Has("texCoord") && t.Get("texCoord").IsInt() ? t.Get("texCoord").GetNumberAsInt() : 0;
  if (scale && t.Has("scale") && t.Get("scale").IsNumber()) *scale = float(t.Get("scale").GetNumberAsDouble());
  tinygltf::ExtensionMap inner;
  if (t.Has("extensions") && t.Get("extensions").IsObject())
    for (const auto& k : t.Get("extensions").Keys()) inner[k] = t.Get("extensions").Get(k);
  return texture_ref(m, index, texcoord, inner, who + "." + key, warnings);
}


// KHR_materials_ior and _specular set the dielectric F0, KHR_materials_clearcoat the coat,
// KHR_materials_sheen the sheen, and
// SHOWROOM_materials_carpaint the paint; each is validated here (the schema checked the types).
void read_material_extensions(const tinygltf::Model& m, const tinygltf::Material& g, const std::string& who, Material& out,
                              std::vector<std::string>& warnings) {
  const auto& ext = g.extensions;
  float ior = 1.5f;
  if (auto it = ext.find("KHR_materials_ior"); it != ext.end()) {
    ior = number(it->second, "ior", 1.5f);
    // The extension allows 0 (a perfect specular reflector): F0 = 1.
    if (!std::isfinite(ior) || (ior != 0.0f && ior < 1.0f) || ior > 10.0f)
      throw invalid_scene(who + ".extensions.KHR_materials_ior.ior must be 0 or from 1 to 10, got " + std::to_string(ior));
  }
  float f0 = ior == 0.0f ? 1.0f : std::pow((ior - 1.0f) / (ior + 1.0f), 2.0f);
  if (auto it = ext.find("KHR_materials_specular"); it != ext.end()) {
    std::string w = who + ".extensions.KHR_materials_specular";
    float factor = number(it->second, "specularFactor", 1.0f);
    glm::vec3 color = vec3_of(it->second, "specularColorFactor", glm::vec3(1.0f));
    if (!std::isfinite(factor) || factor < 0.0f || factor > 1.0f || !finite(color) || glm::any(glm::lessThan(color, glm::vec3(0.0f))))
      throw invalid_scene(w + " needs specularFactor in 0..1 and a non-negative specularColorFactor");
    // The G-buffer holds one dielectric F0: the colour's luminance scales it.
    float luma = 0.2126f * color.r + 0.7152f * color.g + 0.0722f * color.b;
    if (glm::length(color - glm::vec3(luma)) > 1e-3f)
      warnings.push_back(w + ".specularColorFactor is drawn as its luminance (a grey F0 tint)");
    if (it->second.Has("specularTexture") || it->second.Has("specularColorTexture"))
      warnings.push_back(w + ": specularTexture and specularColorTexture are not drawn; the factors are");
    f0 = std::min(f0 * luma, 1.0f) * factor;
    out.specular = factor;
  }
  // F0 = 0.16 reflectivity^2, the G-buffer's mapping (Filament's): up to F0 16%.
  if (f0 > 0.16f) warnings.push_back(who + ": a dielectric F0 of " + std::to_string(f0) + " is drawn as 0.16, the most the G-buffer holds");
  out.reflectivity = std::sqrt(std::min(f0, 0.16f) / 0.16f);
  if (auto it = ext.find("KHR_materials_clearcoat"); it != ext.end()) {
    std::string w = who + ".extensions.KHR_materials_clearcoat";
    out.clearcoat = number(it->second, "clearcoatFactor", 0.0f);
    out.clearcoat_roughness = number(it->second, "clearcoatRoughnessFactor", 0.0f);
    if (!std::isfinite(out.clearcoat) || !std::isfinite(out.clearcoat_roughness) || out.clearcoat < 0 || out.clearcoat > 1 ||
        out.clearcoat_roughness < 0 || out.clearcoat_roughness > 1)
      throw invalid_scene(w + ": clearcoatFactor and clearcoatRoughnessFactor must be in 0..1");
    out.textures[clearcoat] = ext_texture(m, it->second, "clearcoatTexture", w, warnings);
    out.textures[clearcoat_roughness] = ext_texture(m, it->second, "clearcoatRoughnessTexture", w, warnings);
    out.textures[clearcoat_normal] = ext_texture(m, it->second, "clearcoatNormalTexture", w, warnings, &out.clearcoat_normal_scale);
    if (!std::isfinite(out.clearcoat_normal_scale)) throw invalid_scene(w + ".clearcoatNormalTexture.scale is not finite");
  }
  if (auto it = ext.find("KHR_materials_sheen"); it != ext.end()) {
    std::string w = who + ".extensions.KHR_materials_sheen";
    out.sheen_color = vec3_of(it->second, "sheenColorFactor", glm::vec3(0.0f));
    out.sheen_roughness = number(it->second, "sheenRoughnessFactor", 0.0f);
    if (!finite(out.sheen_color) || glm::any(glm::lessThan(out.sheen_color, glm::vec3(0.0f))) ||
        glm::any(glm::greaterThan(out.sheen_color, glm::vec3(1.0f))) || !std::isfinite(out.sheen_roughness) ||
        out.sheen_roughness < 0.0f || out.sheen_roughness > 1.0f)
      throw invalid_scene(w + ": sheenColorFactor must be three numbers in 0..1 and sheenRoughnessFactor in 0..1");
    out.textures[sheen_color] = ext_texture(m, it->second, "sheenColorTexture", w, warnings);
    out.textures[sheen_roughness] = ext_texture(m, it->second, "sheenRoughnessTexture", w, warnings);
  }
  if (auto it = ext.find("KHR_materials_transmission"); it != ext.end()) {
    std::string w = who + ".extensions.KHR_materials_transmission";
    out.transmission = number(it->second, "transmissionFactor", 0.0f);
    if (!std::isfinite(out.transmission) || out.transmission < 0.0f || out.transmission > 1.0f)
      throw invalid_scene(w + ".transmissionFactor must be in 0..1");
    if (it->second.Has("transmissionTexture")) warnings.push_back(w + ".transmissionTexture is not drawn; the factor is");
  }
  if (auto it = ext.find("KHR_materials_volume"); it != ext.end()) {
    std::string w = who + ".extensions.KHR_materials_volume";
    out.thickness = number(it->second, "thicknessFactor", 0.0f);
    out.attenuation_distance = number(it->second, "attenuationDistance", 0.0f);
    out.attenuation_color = vec3_of(it->second, "attenuationColor", glm::vec3(1.0f));
    if (!std::isfinite(out.thickness) || out.thickness < 0.0f || !std::isfinite(out.attenuation_distance) ||
        out.attenuation_distance < 0.0f || !finite(out.attenuation_color) ||
        glm::any(glm::lessThan(out.attenuation_color, glm::vec3(0.0f))) || glm::any(glm::greaterThan(out.attenuation_color, glm::vec3(1.0f))))
      throw invalid_scene(w + ": thicknessFactor and attenuationDistance must be non-negative, attenuationColor in 0..1");
    if (it->second.Has("thicknessTexture")) warnings.push_back(w + ".thicknessTexture is not drawn; the factor is");
  }
  if (auto it = ext.find("SHOWROOM_materials_carpaint"); it != ext.end()) {
    std::string w = who + ".extensions.SHOWROOM_materials_carpaint";
    CarPaint& p = out.carpaint;
    p.enabled = true;
    // Our own extension: strict, as its schema (docs/carpaint.schema.json) says.
    for (const auto& key : it->second.Keys())
      if (key != "flakeDensity" && key != "flakeSize" && key != "flakeRoughness" && key != "flakeColor" && key != "flipColor" &&
          key != "flipStrength" && key != "extensions" && key != "extras")
        throw invalid_scene(w + " has no property " + quote(key) +
                            "; it has flakeDensity, flakeSize, flakeRoughness, flakeColor, flipColor, flipStrength");
    p.flake_density = number(it->second, "flakeDensity", p.flake_density);
    p.flake_size = number(it->second, "flakeSize", p.flake_size);
    p.flake_roughness = number(it->second, "flakeRoughness", p.flake_roughness);
    p.flake_color = vec3_of(it->second, "flakeColor", p.flake_color);
    p.flip_color = vec3_of(it->second, "flipColor", p.flip_color);
    p.flip_strength = number(it->second, "flipStrength", p.flip_strength);
    auto in01 = [](float x) { return std::isfinite(x) && x >= 0.0f && x <= 1.0f; };
    if (!in01(p.flake_density) || !in01(p.flake_roughness) || !in01(p.flip_strength))
      throw invalid_scene(w + ": flakeDensity, flakeRoughness and flipStrength must be in 0..1");
    if (!std::isfinite(p.flake_size) || p.flake_size < 1e-6f || p.flake_size > 1.0f)
      throw invalid_scene(w + ".flakeSize must be from 1e-6 to 1 (world units)");
    for (glm::vec3 c : {p.flake_color, p.flip_color})
      if (!finite(c) || glm::any(glm::lessThan(c, glm::vec3(0.0f))) || glm::any(glm::greaterThan(c, glm::vec3(1.0f))))
        throw invalid_scene(w + ": flakeColor and flipColor must be three numbers in 0..1");
    // Paint has a clear coat: a smooth one unless KHR_materials_clearcoat says otherwise.
    if (ext.find("KHR_materials_clearcoat") == ext.end()) out.clearcoat = 1.0f, out.clearcoat_roughness = 0.03f;
  }
}
}  // namespace

float number(const tinygltf::Value& v, const char* key, float fallback) {
  return v.Has(key) && v.Get(key).IsNumber() ? float(v.Get(key).GetNumberAsDouble()) : fallback;
}
glm::vec3 vec3_of(const tinygltf::Value& v, const char* key, glm::vec3 fallback) {
  if (!v.Has(key) || !v.Get(key).IsArray() || v.Get(key).ArrayLen() != 3) return fallback;
  const auto& a = v.Get(key);
  return glm::vec3(a.Get(0).GetNumberAsDouble(), a.Get(1).GetNumberAsDouble(), a.Get(2).GetNumberAsDouble());
}

Material convert_material(const tinygltf::Model& m, size_t i, std::vector<std::string>& warnings) {
  const auto& g = m.materials[i];
  std::string who = idx("materials", i);
  Material out;
  out.name = g.name.empty() ? who : g.name;
  const auto& pbr = g.pbrMetallicRoughness;
  if (pbr.baseColorFactor.size() == 4)
    out.base_color = glm::vec4(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2], pbr.baseColorFactor[3]);
  out.metallic = float(pbr.metallicFactor);
  out.roughness = float(pbr.roughnessFactor);
  if (g.emissiveFactor.size() == 3) out.emissive = glm::vec3(g.emissiveFactor[0], g.emissiveFactor[1], g.emissiveFactor[2]);
  out.emissive *= float(ext_number(g.extensions, "KHR_materials_emissive_strength", "emissiveStrength", 1.0));
  out.normal_scale = float(g.normalTexture.scale);
  out.occlusion_strength = float(g.occlusionTexture.strength);
  out.alpha_cutoff = float(g.alphaCutoff);
  out.double_sided = g.doubleSided;
  if (g.alphaMode == "MASK") out.alpha_mode = AlphaMode::mask;
  else if (g.alphaMode == "BLEND") out.alpha_mode = AlphaMode::blend;
  else if (g.alphaMode != "OPAQUE" && !g.alphaMode.empty())
    throw invalid_scene(who + ".alphaMode " + quote(g.alphaMode) + " is not OPAQUE, MASK or BLEND");
  if (!finite(out.base_color) || !finite(out.emissive) || !finite(out.metallic) || !finite(out.roughness) ||
      !finite(out.normal_scale) || !finite(out.occlusion_strength) || !finite(out.alpha_cutoff))
    throw invalid_scene(who + " has a factor that is NaN or Inf");
  if (glm::any(glm::lessThan(out.emissive, glm::vec3(0.0f)))) throw invalid_scene(who + ".emissiveFactor is negative");
  out.base_color = glm::clamp(out.base_color, glm::vec4(0.0f), glm::vec4(1.0f));
  out.metallic = std::clamp(out.metallic, 0.0f, 1.0f);
  out.roughness = std::clamp(out.roughness, 0.0f, 1.0f);
  out.textures[base_color] = texture_ref(m, pbr.baseColorTexture.index, pbr.baseColorTexture.texCoord,
                                         pbr.baseColorTexture.extensions, who + ".pbrMetallicRoughness.baseColorTexture", warnings);
  out.textures[metallic_roughness] =
      texture_ref(m, pbr.metallicRoughnessTexture.index, pbr.metallicRoughnessTexture.texCoord,
                  pbr.metallicRoughnessTexture.extensions, who + ".pbrMetallicRoughness.metallicRoughnessTexture", warnings);
  out.textures[normal] = texture_ref(m, g.normalTexture.index, g.normalTexture.texCoord, g.normalTexture.extensions,
                                     who + ".normalTexture", warnings);
  out.textures[occlusion] = texture_ref(m, g.occlusionTexture.index, g.occlusionTexture.texCoord,
                                        g.occlusionTexture.extensions, who + ".occlusionTexture", warnings);
  out.textures[emissive] = texture_ref(m, g.emissiveTexture.index, g.emissiveTexture.texCoord, g.emissiveTexture.extensions,
                                       who + ".emissiveTexture", warnings);
  read_material_extensions(m, g, who, out, warnings);
  read_subsurface(g, who, out, warnings);  // after the volume, whose attenuation it reads
  // extras.showroom.glow: true, or {"power": P}. Extras, not an extension: a viewer that does not
  // know it draws the plain emissive surface.
  if (g.extras.IsObject() && g.extras.Has("showroom") && g.extras.Get("showroom").IsObject() &&
      g.extras.Get("showroom").Has("glow")) {
    const auto& glow = g.extras.Get("showroom").Get("glow");
    std::string w = who + ".extras.showroom.glow";
    if (glow.IsBool()) {
      out.glow_power = glow.Get<bool>() ? 2.0f : 0.0f;
    } else if (glow.IsObject()) {
      out.glow_power = number(glow, "power", 2.0f);
      if (!std::isfinite(out.glow_power) || out.glow_power < 0.0f || out.glow_power > 16.0f)
        throw invalid_scene(w + ".power must be from 0 to 16");
    } else {
      throw invalid_scene(w + " must be true, false or {\"power\": P}");
    }
    if (out.glow_power > 0.0f && out.emissive == glm::vec3(0.0f))
      warnings.push_back(w + ": the material has no emissive colour, so it glows black");
  }
  return out;
}

std::vector<std::string> read_variants(const tinygltf::Model& m) {
  std::vector<std::string> names;
  auto it = m.extensions.find("KHR_materials_variants");
  if (it == m.extensions.end()) return names;
  const auto& v = it->second;
  if (!v.Has("variants") || !v.Get("variants").IsArray())
    throw invalid_scene("extensions.KHR_materials_variants needs a 'variants' array");
  const auto& list = v.Get("variants");
  for (size_t i = 0; i < list.ArrayLen(); ++i) {
    const auto& e = list.Get(int(i));
    if (!e.IsObject() || !e.Has("name") || !e.Get("name").IsString())
      throw invalid_scene("extensions.KHR_materials_variants.variants[" + std::to_string(i) + "] needs a name");
    std::string name = e.Get("name").Get<std::string>();
    if (std::find(names.begin(), names.end(), name) != names.end())
      throw invalid_scene("extensions.KHR_materials_variants names variant " + quote(name) + " twice");
    names.push_back(name);
  }
  return names;
}

std::vector<std::pair<uint32_t, uint32_t>> variant_mappings(const tinygltf::Model& model, const tinygltf::Primitive& prim,
                                                            size_t variant_count, const std::string& who) {
  std::vector<std::pair<uint32_t, uint32_t>> out;
  auto it = prim.extensions.find("KHR_materials_variants");
  if (it == prim.extensions.end()) return out;
  std::string w = who + ".extensions.KHR_materials_variants";
  const auto& v = it->second;
  if (!v.Has("mappings") || !v.Get("mappings").IsArray()) throw invalid_scene(w + " needs a 'mappings' array");
  const auto& maps = v.Get("mappings");
  for (size_t i = 0; i < maps.ArrayLen(); ++i) {
    const auto& m = maps.Get(int(i));
    std::string wi = w + ".mappings[" + std::to_string(i) + "]";
    if (!m.IsObject() || !m.Has("material") || !m.Get("material").IsInt() || !m.Has("variants") ||
        !m.Get("variants").IsArray())
      throw invalid_scene(wi + " needs 'material' and 'variants'");
    int mat = m.Get("material").GetNumberAsInt();
    if (mat < 0 || size_t(mat) >= model.materials.size())
      throw invalid_scene(wi + ".material names materials[" + std::to_string(mat) + "], which does not exist");
    const auto& vs = m.Get("variants");
    for (size_t k = 0; k < vs.ArrayLen(); ++k) {
      int vi = vs.Get(int(k)).IsInt() ? vs.Get(int(k)).GetNumberAsInt() : -1;
      if (vi < 0 || size_t(vi) >= variant_count)
        throw invalid_scene(wi + ".variants[" + std::to_string(k) + "] is not one of the " +
                            std::to_string(variant_count) + " variants");
      for (auto& [ov, om] : out)
        if (int(ov) == vi) throw invalid_scene(wi + " maps variant " + std::to_string(vi) + " a second time");
      out.push_back({uint32_t(vi), uint32_t(mat)});
    }
  }
  return out;
}

}  // namespace showroom::scene::gltf
