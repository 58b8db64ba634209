// Reading a line of plain decimals in one pass over its bytes: SSE2 on every x86-64
// CPU, AVX2 or AVX-512 where the CPU has it (see scan_parsing.h). None on other CPUs or
// with LIDARLOC_PORTABLE_LINE_READER (CMake option).
#include <algorithm>
#include <cstddef>
#include <cstdint>

#if defined(__x86_64__) && !defined(LIDARLOC_PORTABLE_LINE_READER)
#define LIDARLOC_LINE_READERS 1
#include <immintrin.h>
#endif

#include "pipeline/recording/scan_parsing.h"

namespace lidarloc::scan_parsing {

#if defined(LIDARLOC_LINE_READERS)
namespace {

__m128i loadSixteen(const void* q) { return _mm_loadu_si128(static_cast<const __m128i*>(q)); }

// Bit i set where byte i of the 64 at p is of the class.
struct ByteClasses {
  std::uint64_t space = 0, newline = 0, dot = 0, minus = 0, digit = 0;
};

// A line's byte classes, limited to it, where it is `values` tokens of digits with at most
// one dot and a leading minus each and single spaces between them; the readers check each
// token's digit count (an empty token has none).
struct PlainLine {
  unsigned length;  // bytes before the newline
  std::uint64_t digit, dot, minus;
  std::uint64_t token_ends;       // the space or newline after each token
  std::uint64_t fraction_digits;  // the digits after a dot
};

// What the three readers accept, from the classes of the 64 bytes at the line's start.
inline bool plainLine(const ByteClasses& c, std::size_t values, PlainLine& out) {
  if (c.newline == 0 || (c.newline & 1)) return false;
  const auto length = static_cast<unsigned>(__builtin_ctzll(c.newline));
  const std::uint64_t line = (std::uint64_t{1} << length) - 1;
  const std::uint64_t digit = c.digit & line, space = c.space & line, dot = c.dot & line, minus = c.minus & line;
  const std::uint64_t token_ends = space | (std::uint64_t{1} << length);
  // With at most one dot a token, ends - dots sets each dot's bits up to its token's end
  // (and the lone end bit of a token without one); a second dot in a token clears its bit.
  const std::uint64_t from_dots = token_ends - dot;
  if ((digit | space | dot | minus) != line || (minus & ~((space << 1) | 1)) || (from_dots & dot) != dot ||
      static_cast<std::size_t>(__builtin_popcountll(space)) + 1 != values)
    return false;
  out = {length, digit, dot, minus, token_ends, from_dots & digit};
  return true;
}

ByteClasses classifySixtyFourBytes(const char* p) {
  ByteClasses c;
  const __m128i space = _mm_set1_epi8(' '), newline = _mm_set1_epi8('\n'), dot = _mm_set1_epi8('.'),
                minus = _mm_set1_epi8('-'), below_zero = _mm_set1_epi8('0' - 1), above_nine = _mm_set1_epi8('9' + 1);
  for (int block = 0; block < 4; ++block) {
    const __m128i bytes = loadSixteen(p + 16 * block);
    auto bits = [&](__m128i matches) {
      return std::uint64_t{static_cast<std::uint16_t>(_mm_movemask_epi8(matches))} << (16 * block);
    };
    c.space |= bits(_mm_cmpeq_epi8(bytes, space));
    c.newline |= bits(_mm_cmpeq_epi8(bytes, newline));
    c.dot |= bits(_mm_cmpeq_epi8(bytes, dot));
    c.minus |= bits(_mm_cmpeq_epi8(bytes, minus));
    c.digit |= bits(_mm_and_si128(_mm_cmpgt_epi8(bytes, below_zero), _mm_cmplt_epi8(bytes, above_nine)));
  }
  return c;
}

// 16 bytes loaded at kRising + n have their n high bytes set; at kFalling + 16 - n, their
// n low bytes.
constexpr unsigned char kRising[32] = {0,    0,    0,    0,    0,    0,    0,    0,    0,    0,    0,
                                       0,    0,    0,    0,    0,    0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
                                       0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
constexpr unsigned char kFalling[32] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
                                        0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0,    0,    0,    0,    0,    0,
                                        0,    0,    0,    0,    0,    0,    0,    0,    0,    0};

// The digits of the `length` (at most 16) characters that end at token_end, as one
// integer: all but a dot `dot` characters into them (-1: no dot).
// The 16 bytes that end with the token are loaded, those before it cleared and the
// digits before the dot moved up a byte onto it, so that the digits end in the top
// byte with zeros below them; then they are added up.
std::uint64_t mantissaOfToken(const char* token_end, int length, int dot) {
  __m128i digits = _mm_xor_si128(loadSixteen(token_end - 16), _mm_set1_epi8('0'));
  digits = _mm_and_si128(digits, loadSixteen(kRising + length));
  const int dot_byte = dot >= 0 ? 16 - length + dot : 0;  // without a dot, byte 0 holds no digit
  const __m128i before_dot = loadSixteen(kFalling + 16 - dot_byte);
  const __m128i through_dot = loadSixteen(kFalling + 15 - dot_byte);
  digits = _mm_or_si128(_mm_andnot_si128(through_dot, digits), _mm_slli_si128(_mm_and_si128(digits, before_dot), 1));
  // Digit pairs, quads and halves added up in 16- and 32-bit lanes (the first digit of a
  // pair is its low byte).
  const __m128i pairs = _mm_add_epi16(_mm_mullo_epi16(_mm_and_si128(digits, _mm_set1_epi16(0xFF)), _mm_set1_epi16(10)),
                                      _mm_srli_epi16(digits, 8));
  const __m128i quads = _mm_madd_epi16(pairs, _mm_set1_epi32(100 | (1 << 16)));
  const __m128i halves = _mm_madd_epi16(_mm_packs_epi32(quads, quads), _mm_set1_epi32(10000 | (1 << 16)));
  const auto first = static_cast<std::uint32_t>(_mm_cvtsi128_si32(halves));
  const auto second = static_cast<std::uint32_t>(_mm_cvtsi128_si32(_mm_srli_si128(halves, 4)));
  return std::uint64_t{first} * 100000000 + second;
}

bool parseLineSse2(const char*& p, std::size_t values, float* row) {
  // Where the line's bytes are classified at once, every token's bounds are known before
  // any is read: the tokens are read side by side instead of each waiting for the
  // previous one's last digit, and nothing branches on a token's length. ASCII PLY
  // reads about 1.8 times as fast on one core (see the README).
  PlainLine l;
  if (!plainLine(classifySixtyFourBytes(p), values, l)) return false;
  std::uint64_t ends_left = l.token_ends;
  int begin = 0;
  for (std::size_t k = 0; k < values; ++k) {
    const int finish = __builtin_ctzll(ends_left);
    ends_left &= ends_left - 1;
    const std::uint64_t token_dot = l.dot & (((std::uint64_t{1} << finish) - 1) & ~((std::uint64_t{1} << begin) - 1));
    const int negative = static_cast<int>((l.minus >> begin) & 1);
    const int dot_at = token_dot ? __builtin_ctzll(token_dot) : finish;
    const int token_length = finish - begin - negative;
    const int digits = token_dot ? token_length - 1 : token_length;
    if (digits == 0 || digits > 15) return false;
    const int fraction_digits = token_dot ? finish - dot_at - 1 : 0;
    // As fast_float reads them (Clinger's fast path): the digits, exact in a double, over an exact power of ten.
    const double magnitude =
        static_cast<double>(mantissaOfToken(p + finish, token_length, token_dot ? dot_at - begin - negative : -1)) /
        kPowersOfTen[fraction_digits];
    row[k] = static_cast<float>(negative ? -magnitude : magnitude);
    begin = finish + 1;
  }
  p += l.length + 1;
  return true;
}

// ---------------------------------------------------------------- AVX2
#define LIDARLOC_AVX2_LINE_READER __attribute__((target("avx2,bmi,bmi2,popcnt")))

// pshufb controls that take a token's digits out of the 16 bytes ending with it, right-
// aligned with zeros before them: [digits][f][byte], f the digits after its dot (all of
// them without a dot), those before the dot moved up a byte over it.
struct DigitShuffles {
  alignas(16) std::uint8_t control[16][16][16];
};
constexpr DigitShuffles makeDigitShuffles() {
  DigitShuffles shuffles{};
  for (int digits = 0; digits < 16; ++digits)
    for (int after_dot = 0; after_dot < 16; ++after_dot)
      for (int byte = 0; byte < 16; ++byte)
        shuffles.control[digits][after_dot][byte] = static_cast<std::uint8_t>(after_dot > digits       ? 0x80
                                                                              : byte >= 16 - after_dot ? byte
                                                                              : byte >= 16 - digits    ? byte - 1
                                                                                                       : 0x80);
  return shuffles;
}
constexpr DigitShuffles kDigitShuffles = makeDigitShuffles();

// 10^k, and -10^k at k + 16: a division by it gives the token's sign too.
struct SignedPowersOfTen {
  double value[32];
};
constexpr SignedPowersOfTen makeSignedPowersOfTen() {
  SignedPowersOfTen powers{};
  for (int k = 0; k < 16; ++k) {
    powers.value[k] = kPowersOfTen[k];
    powers.value[k + 16] = -kPowersOfTen[k];
  }
  return powers;
}
constexpr SignedPowersOfTen kSignedPowersOfTen = makeSignedPowersOfTen();

// Bit i set where byte i of the 64 in (low, high) equals c.
LIDARLOC_AVX2_LINE_READER std::uint64_t bytesEqual(__m256i low, __m256i high, char c) {
  const __m256i wanted = _mm256_set1_epi8(c);
  return std::uint64_t{static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_cmpeq_epi8(low, wanted)))} |
         std::uint64_t{static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_cmpeq_epi8(high, wanted)))} << 32;
}

// Where a token ends and which shuffle and power of ten read it.
struct TokenPlan {
  unsigned end;
  const std::uint8_t* shuffle;
  unsigned power;
};

// Tokens k and k + 1, one in each 128-bit lane: the first 8 of their 16 right-aligned
// digits as an integer in 32-bit element 0 of the lane, the last 8 in element 1.
LIDARLOC_AVX2_LINE_READER __m256i tokenPairOctets(const char* line, const TokenPlan* plan) {
  const __m256i bytes = _mm256_set_m128i(_mm_loadu_si128(reinterpret_cast<const __m128i*>(line + plan[1].end - 16)),
                                         _mm_loadu_si128(reinterpret_cast<const __m128i*>(line + plan[0].end - 16)));
  const __m256i control = _mm256_set_m128i(_mm_load_si128(reinterpret_cast<const __m128i*>(plan[1].shuffle)),
                                           _mm_load_si128(reinterpret_cast<const __m128i*>(plan[0].shuffle)));
  const __m256i digits = _mm256_shuffle_epi8(_mm256_sub_epi8(bytes, _mm256_set1_epi8('0')), control);
  const __m256i pairs = _mm256_maddubs_epi16(digits, _mm256_set1_epi16(10 | (1 << 8)));
  const __m256i quads = _mm256_madd_epi16(pairs, _mm256_set1_epi32(100 | (1 << 16)));
  return _mm256_madd_epi16(_mm256_packus_epi32(quads, quads), _mm256_set1_epi32(10000 | (1 << 16)));
}

// The tokens' bounds, digit counts and signs from the line's byte masks, one bit scan
// a token; then four tokens at a time: digits by a shuffle a token, added up side by
// side, one division for the four.
LIDARLOC_AVX2_LINE_READER bool parseLineAvx2(const char*& p, std::size_t values, float* row) {
  const __m256i low = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  const __m256i high = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32));
  const __m256i nine = _mm256_set1_epi8(9);
  const __m256i low_digits = _mm256_sub_epi8(low, _mm256_set1_epi8('0'));
  const __m256i high_digits = _mm256_sub_epi8(high, _mm256_set1_epi8('0'));
  ByteClasses c;
  c.newline = bytesEqual(low, high, '\n');
  c.space = bytesEqual(low, high, ' ');
  c.dot = bytesEqual(low, high, '.');
  c.minus = bytesEqual(low, high, '-');
  c.digit = std::uint64_t{static_cast<std::uint32_t>(
                _mm256_movemask_epi8(_mm256_cmpeq_epi8(_mm256_min_epu8(low_digits, nine), low_digits)))} |
            std::uint64_t{static_cast<std::uint32_t>(
                _mm256_movemask_epi8(_mm256_cmpeq_epi8(_mm256_min_epu8(high_digits, nine), high_digits)))}
                << 32;
  PlainLine l;
  if (!plainLine(c, values, l)) return false;

  // Past the last token: the line's first 16 bytes, read as no digits.
  TokenPlan plan[8];
  for (TokenPlan& token : plan) token = {16, &kDigitShuffles.control[0][0][0], 0};
  std::uint64_t ends_left = l.token_ends;
  unsigned start = 0;
  for (std::size_t k = 0; k < values; ++k) {
    const auto end = static_cast<unsigned>(_tzcnt_u64(ends_left));
    ends_left = _blsr_u64(ends_left);
    const std::uint64_t token = _bzhi_u64(~std::uint64_t{0}, end) & ~_bzhi_u64(~std::uint64_t{0}, start);
    const auto digits = static_cast<unsigned>(_mm_popcnt_u64(l.digit & token));
    const auto fraction = static_cast<unsigned>(_mm_popcnt_u64(l.fraction_digits & token));
    // 1 to 15 digits: exact in a double, and so is 10^15.
    if (digits - 1 > 14) return false;
    const unsigned shifted = (l.dot & token) ? fraction : digits;
    plan[k] = {end, &kDigitShuffles.control[digits][shifted][0],
               fraction + 16 * static_cast<unsigned>((l.minus >> start) & 1)};
    start = end + 1;
  }

  for (std::size_t first = 0; first < values; first += 4) {
    const TokenPlan* four = plan + first;
    const std::size_t count = std::min<std::size_t>(4, values - first);
    const __m256i second_pair = count > 2 ? tokenPairOctets(p, four + 2) : _mm256_setzero_si256();
    // Elements 0-3: each token's first 8 digits; 4-7: its last 8.
    const __m256i octets = _mm256_permutevar8x32_epi32(_mm256_unpacklo_epi64(tokenPairOctets(p, four), second_pair),
                                                       _mm256_set_epi32(7, 3, 5, 1, 6, 2, 4, 0));
    // Exact: fewer than 16 digits in all.
    const __m256d mantissas =
        _mm256_add_pd(_mm256_mul_pd(_mm256_cvtepi32_pd(_mm256_castsi256_si128(octets)), _mm256_set1_pd(1e8)),
                      _mm256_cvtepi32_pd(_mm256_extracti128_si256(octets, 1)));
    const __m256d powers =
        _mm256_set_pd(kSignedPowersOfTen.value[four[3].power], kSignedPowersOfTen.value[four[2].power],
                      kSignedPowersOfTen.value[four[1].power], kSignedPowersOfTen.value[four[0].power]);
    const __m128 read = _mm256_cvtpd_ps(_mm256_div_pd(mantissas, powers));
    if (count == 4) {
      _mm_storeu_ps(row + first, read);
    } else {
      const __m128i lanes = _mm_cmpgt_epi32(_mm_set1_epi32(static_cast<int>(count)), _mm_set_epi32(3, 2, 1, 0));
      _mm_maskstore_ps(row + first, lanes, read);
    }
  }
  p += l.length + 1;
  return true;
}

// ---------------------------------------------------------------- AVX-512
// GCC 12.0-12.2's AVX-512 intrinsics pass a deliberately uninitialized operand where
// every lane is written, which -Wmaybe-uninitialized reports where they are inlined.
#if !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#define LIDARLOC_AVX512_LINE_READER \
  __attribute__((target("avx512f,avx512bw,avx512vl,avx512dq,avx512vbmi2,avx512vpopcntdq,bmi,bmi2,popcnt")))

// Per token (in 64-bit lanes): how many bits of `mask` lie in it.
LIDARLOC_AVX512_LINE_READER __m512i bitsPerToken(__m512i below_token_ends, std::uint64_t mask) {
  const __m512i through =
      _mm512_popcnt_epi64(_mm512_and_si512(below_token_ends, _mm512_set1_epi64(static_cast<long long>(mask))));
  return _mm512_sub_epi64(through, _mm512_alignr_epi64(through, _mm512_setzero_si512(), 7));
}

// The digits in each 16-byte lane (right-aligned, zeros before them) as one integer,
// in 64-bit lanes 0, 2, 4 and 6.
LIDARLOC_AVX512_LINE_READER __m512i laneMantissas(__m512i digits) {
  const __m512i pairs = _mm512_maddubs_epi16(digits, _mm512_set1_epi16(10 | (1 << 8)));
  const __m512i quads = _mm512_madd_epi16(pairs, _mm512_set1_epi32(100 | (1 << 16)));
  const __m512i octs = _mm512_madd_epi16(_mm512_packus_epi32(quads, quads), _mm512_set1_epi32(10000 | (1 << 16)));
  return _mm512_add_epi64(_mm512_mul_epu32(octs, _mm512_set1_epi64(100000000)), _mm512_srli_epi64(octs, 32));
}

// The digits of tokens 4 * half to 4 * half + 3 (from `digits`, where they come first),
// each right-aligned in a 16-byte lane.
LIDARLOC_AVX512_LINE_READER __m512i tokenLanes(__m512i digits, __m128i digit_counts, int half) {
  const __m512i lane = _mm512_set_epi64(0x0303030303030303, 0x0303030303030303, 0x0202020202020202, 0x0202020202020202,
                                        0x0101010101010101, 0x0101010101010101, 0, 0);
  const __m512i byte_in_lane =
      _mm512_broadcast_i32x4(_mm_set_epi8(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0));
  // Every byte of lane k gets the count of token 4 * half + k.
  const __m512i index = _mm512_add_epi8(lane, _mm512_set1_epi8(static_cast<char>(4 * half)));
  const __m512i counts = _mm512_shuffle_epi8(_mm512_broadcast_i32x4(digit_counts), index);
  const __mmask64 places = _mm512_cmpge_epu8_mask(_mm512_add_epi8(counts, byte_in_lane), _mm512_set1_epi8(16));
  return _mm512_maskz_expand_epi8(places, digits);
}

alignas(64) constexpr std::uint8_t kByteIndex[64] = {0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  10, 11, 12, 13, 14, 15,
                                                     16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31,
                                                     32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47,
                                                     48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63};

// Up to 8 tokens side by side, one in each 64-bit lane: their bounds, digit counts, signs
// and fraction lengths from the line's byte masks, their digits moved into 16-byte lanes
// (compress and expand), added up there, and one division for all of them.
LIDARLOC_AVX512_LINE_READER bool parseLineAvx512(const char*& p, std::size_t values, float* row) {
  const __m512i bytes = _mm512_loadu_si512(p);
  const __m512i digit_values = _mm512_sub_epi8(bytes, _mm512_set1_epi8('0'));
  ByteClasses c;
  c.newline = _mm512_cmpeq_epi8_mask(bytes, _mm512_set1_epi8('\n'));
  c.space = _mm512_cmpeq_epi8_mask(bytes, _mm512_set1_epi8(' '));
  c.dot = _mm512_cmpeq_epi8_mask(bytes, _mm512_set1_epi8('.'));
  c.minus = _mm512_cmpeq_epi8_mask(bytes, _mm512_set1_epi8('-'));
  c.digit = _mm512_cmplt_epu8_mask(digit_values, _mm512_set1_epi8(10));
  PlainLine l;
  if (!plainLine(c, values, l)) return false;

  const __mmask8 tokens = static_cast<__mmask8>(_bzhi_u32(0xFF, static_cast<unsigned>(values)));
  const __m512i one = _mm512_set1_epi64(1);
  const __m512i end_at = _mm512_cvtepu8_epi64(
      _mm512_castsi512_si128(_mm512_maskz_compress_epi8(l.token_ends, _mm512_load_si512(kByteIndex))));
  const __m512i below_ends = _mm512_sub_epi64(_mm512_sllv_epi64(one, end_at), one);
  const __m512i digit_count = _mm512_maskz_mov_epi64(tokens, bitsPerToken(below_ends, l.digit));
  // 1 to 15 digits: exact in a double, and so is 10^15.
  if (_mm512_mask_cmple_epu64_mask(tokens, _mm512_sub_epi64(digit_count, one), _mm512_set1_epi64(14)) != tokens)
    return false;
  const __m512i fraction_digits = bitsPerToken(below_ends, l.fraction_digits);
  const __m512i negative = bitsPerToken(below_ends, l.minus);

  const __m128i counts = _mm512_cvtepi64_epi8(digit_count);
  __m512i mantissas = laneMantissas(tokenLanes(_mm512_maskz_compress_epi8(l.digit, digit_values), counts, 0));
  __m512i later = _mm512_setzero_si512();
  if (values > 4) {
    const auto fourth_end = static_cast<unsigned>(_tzcnt_u64(_pdep_u64(std::uint64_t{1} << 3, l.token_ends)));
    const std::uint64_t later_digits = l.digit & (~std::uint64_t{0} << fourth_end);
    later = laneMantissas(tokenLanes(_mm512_maskz_compress_epi8(later_digits, digit_values), counts, 1));
  }
  mantissas = _mm512_permutex2var_epi64(mantissas, _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0), later);
  // As fast_float reads them (Clinger's fast path): the digits, exact in a double, over an exact power of ten.
  const __m512d powers =
      _mm512_permutex2var_pd(_mm512_loadu_pd(kPowersOfTen), fraction_digits, _mm512_loadu_pd(kPowersOfTen + 8));
  const __m512d magnitudes = _mm512_div_pd(_mm512_cvtepu64_pd(mantissas), powers);
  const __m512d values_read =
      _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(magnitudes), _mm512_slli_epi64(negative, 63)));
  _mm256_mask_storeu_ps(row, tokens, _mm512_cvtpd_ps(values_read));
  p += l.length + 1;
  return true;
}
#if !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace

bool lineReaderAvailable(LineReader reader) {
  if (reader == LineReader::kSse2) return true;
  __builtin_cpu_init();
  if (reader == LineReader::kAvx2)
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2") &&
           __builtin_cpu_supports("popcnt");
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512vbmi2") && __builtin_cpu_supports("avx512vpopcntdq") &&
         __builtin_cpu_supports("bmi2");
}

bool parsePlainDecimalLine(LineReader reader, const char* readable, const char*& p, const char* end, std::size_t values,
                           float* row) {
  // The SSE2 reader loads the 16 bytes that end with a token: up to 15 before the line.
  if (end - p < 64 || p - readable < 15 || values == 0 || values > 32) return false;
  if (reader == LineReader::kAvx512 && values <= 8) return parseLineAvx512(p, values, row);
  if (reader == LineReader::kAvx2 && values <= 8) return parseLineAvx2(p, values, row);
  return parseLineSse2(p, values, row);
}

namespace {
const LineReader kFastestLineReader = lineReaderAvailable(LineReader::kAvx512) ? LineReader::kAvx512
                                      : lineReaderAvailable(LineReader::kAvx2) ? LineReader::kAvx2
                                                                               : LineReader::kSse2;
}  // namespace

bool parsePlainDecimalLine(const char* readable, const char*& p, const char* end, std::size_t values, float* row) {
  return parsePlainDecimalLine(kFastestLineReader, readable, p, end, values, row);
}
#else
bool lineReaderAvailable(LineReader) { return false; }

bool parsePlainDecimalLine(LineReader, const char*, const char*&, const char*, std::size_t, float*) { return false; }

bool parsePlainDecimalLine(const char*, const char*&, const char*, std::size_t, float*) { return false; }
#endif

}  // namespace lidarloc::scan_parsing
