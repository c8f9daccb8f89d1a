/* OpenEXR reading and writing through the library's C core (OpenEXRCore).
 * We pass our own file streams so that I/O errors keep their errno and the
 * library's messages land in our error buffer instead of on stderr. */
#define _POSIX_C_SOURCE 200809L

#include "core/image.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openexr.h>

typedef struct exr_stream {
    int fd;
    int err_no;     /* errno of the first failed read or write, 0 if none */
    char msg[512];  /* first message the library reported (reading only) */
} exr_stream;

static int64_t stream_read(exr_const_context_t ctxt, void *userdata, void *buffer, uint64_t sz,
                           uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    (void)ctxt;
    (void)error_cb;
    exr_stream *s = userdata;
    unsigned char *p = buffer;
    uint64_t done = 0;
    while (done < sz) {
        ssize_t r = pread(s->fd, p + done, (size_t)(sz - done), (off_t)(offset + done));
        if (r < 0) {
            if (errno == EINTR)
                continue;
            s->err_no = errno;
            return -1;
        }
        if (r == 0)
            break; /* end of file: a short read, the library reports it */
        done += (uint64_t)r;
    }
    return (int64_t)done;
}

static int64_t stream_size(exr_const_context_t ctxt, void *userdata)
{
    (void)ctxt;
    exr_stream *s = userdata;
    struct stat sb;
    return fstat(s->fd, &sb) == 0 ? (int64_t)sb.st_size : -1;
}

static int64_t stream_write(exr_const_context_t ctxt, void *userdata, const void *buffer,
                            uint64_t sz, uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    (void)ctxt;
    (void)error_cb;
    exr_stream *s = userdata;
    const unsigned char *p = buffer;
    uint64_t done = 0;
    while (done < sz) {
        ssize_t r = pwrite(s->fd, p + done, (size_t)(sz - done), (off_t)(offset + done));
        if (r < 0) {
            if (errno == EINTR)
                continue;
            s->err_no = errno;
            return -1;
        }
        done += (uint64_t)r;
    }
    return (int64_t)done;
}

/* Keeps the library's first message for our error. Only used on read
 * contexts: newer OpenEXR versions take a lock in exr_get_user_data on write
 * contexts, which may already be held when the handler runs. */
static void read_error_handler(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)code;
    void *ud = NULL;
    if (!ctxt || exr_get_user_data(ctxt, &ud) != EXR_ERR_SUCCESS || !ud || !msg)
        return;
    exr_stream *s = ud;
    if (s->msg[0] == '\0')
        snprintf(s->msg, sizeof s->msg, "%s", msg);
}

static void silent_error_handler(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    (void)code;
    (void)msg;
}

static pn_status read_failure(const exr_stream *s, exr_result_t rv, const char *path,
                              errbuf *err)
{
    if (s->err_no)
        return pn_error(err, PN_ERROR_IO, "cannot read '%s': %s", path, strerror(s->err_no));
    return pn_error(err, PN_ERROR_PARSE, "'%s': corrupt or unreadable EXR file (%s)", path,
                    s->msg[0] ? s->msg : exr_get_default_error_message(rv));
}

/* Channel slot of an EXR channel name in our image, or -1 to skip it. */
static int channel_slot(const char *name, bool rgb)
{
    if (rgb)
        return strcmp(name, "R") == 0 ? 0 : strcmp(name, "G") == 0 ? 1 : strcmp(name, "B") == 0 ? 2 : -1;
    return strcmp(name, "Y") == 0 ? 0 : -1;
}

/* Decodes one chunk whose top-left pixel is (x0, y0) in image coordinates. */
static exr_result_t decode_chunk(exr_context_t ctxt, const exr_chunk_info_t *ci,
                                 exr_decode_pipeline_t *dec, bool *inited, image *out,
                                 int64_t x0, int64_t y0, bool rgb)
{
    exr_result_t rv = *inited ? exr_decoding_update(ctxt, 0, ci, dec)
                              : exr_decoding_initialize(ctxt, 0, ci, dec);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    if (x0 < 0 || y0 < 0 || x0 + ci->width > (int64_t)out->width ||
        y0 + ci->height > (int64_t)out->height)
        return EXR_ERR_CORRUPT_CHUNK;
    size_t c = out->channels;
    for (int16_t i = 0; i < dec->channel_count; i++) {
        exr_coding_channel_info_t *ch = &dec->channels[i];
        int slot = channel_slot(ch->channel_name, rgb);
        if (slot < 0) {
            ch->decode_to_ptr = NULL; /* skipped by the decoder */
            continue;
        }
        float *dst = out->data + ((size_t)y0 * out->width + (size_t)x0) * c + (size_t)slot;
        ch->decode_to_ptr = (uint8_t *)dst;
        ch->user_pixel_stride = (int32_t)(c * sizeof(float));
        ch->user_line_stride = (int32_t)((size_t)out->width * c * sizeof(float));
        ch->user_data_type = EXR_PIXEL_FLOAT;
        ch->user_bytes_per_element = (int16_t)sizeof(float);
    }
    if (!*inited) {
        rv = exr_decoding_choose_default_routines(ctxt, 0, dec);
        if (rv != EXR_ERR_SUCCESS)
            return rv;
        *inited = true;
    }
    return exr_decoding_run(ctxt, 0, dec);
}

static exr_result_t decode_all(exr_context_t ctxt, exr_storage_t storage,
                               const exr_attr_box2i_t *dw, image *out, bool rgb)
{
    exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
    bool inited = false;
    exr_result_t rv = EXR_ERR_SUCCESS;
    if (storage == EXR_STORAGE_SCANLINE) {
        int32_t lines = 0;
        rv = exr_get_scanlines_per_chunk(ctxt, 0, &lines);
        if (rv == EXR_ERR_SUCCESS && lines <= 0)
            rv = EXR_ERR_BAD_CHUNK_LEADER;
        for (int64_t y = dw->min.y; rv == EXR_ERR_SUCCESS && y <= dw->max.y; y += lines) {
            exr_chunk_info_t ci;
            rv = exr_read_scanline_chunk_info(ctxt, 0, (int)y, &ci);
            if (rv == EXR_ERR_SUCCESS)
                rv = decode_chunk(ctxt, &ci, &dec, &inited, out, 0, (int64_t)ci.start_y - dw->min.y,
                                  rgb);
        }
    } else {
        uint32_t tw = 0, th = 0;
        exr_tile_level_mode_t level_mode;
        exr_tile_round_mode_t round_mode;
        rv = exr_get_tile_descriptor(ctxt, 0, &tw, &th, &level_mode, &round_mode);
        if (rv == EXR_ERR_SUCCESS && (tw == 0 || th == 0))
            rv = EXR_ERR_INVALID_ATTR;
        /* Level 0 is the full-resolution image in every level mode. */
        uint32_t nx = rv == EXR_ERR_SUCCESS ? (out->width + tw - 1) / tw : 0;
        uint32_t ny = rv == EXR_ERR_SUCCESS ? (out->height + th - 1) / th : 0;
        for (uint32_t ty = 0; rv == EXR_ERR_SUCCESS && ty < ny; ty++)
            for (uint32_t tx = 0; rv == EXR_ERR_SUCCESS && tx < nx; tx++) {
                exr_chunk_info_t ci;
                rv = exr_read_tile_chunk_info(ctxt, 0, (int)tx, (int)ty, 0, 0, &ci);
                if (rv == EXR_ERR_SUCCESS)
                    rv = decode_chunk(ctxt, &ci, &dec, &inited, out, (int64_t)tx * tw,
                                      (int64_t)ty * th, rgb);
            }
    }
    exr_result_t drv = exr_decoding_destroy(ctxt, &dec);
    return rv != EXR_ERR_SUCCESS ? rv : drv;
}

pn_status image_read_exr(const char *path, const image_limit *lim, image *out, errbuf *err)
{
    out->width = out->height = out->channels = 0;
    out->data = NULL;
    exr_stream s = {.fd = open(path, O_RDONLY)};
    if (s.fd < 0)
        return pn_error(err, PN_ERROR_IO, "cannot open '%s': %s", path, strerror(errno));

    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = read_error_handler;
    init.user_data = &s;
    init.read_fn = stream_read;
    init.size_fn = stream_size;
    exr_context_t ctxt = NULL;
    pn_status st = PN_OK;
    exr_result_t rv = exr_start_read(&ctxt, path, &init);
    if (rv != EXR_ERR_SUCCESS) {
        st = read_failure(&s, rv, path, err);
        goto done;
    }

    exr_storage_t storage;
    exr_attr_box2i_t dw;
    const exr_attr_chlist_t *chl = NULL;
    if ((rv = exr_get_storage(ctxt, 0, &storage)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_data_window(ctxt, 0, &dw)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_channels(ctxt, 0, &chl)) != EXR_ERR_SUCCESS || !chl) {
        st = read_failure(&s, rv, path, err);
        goto done;
    }
    if (storage != EXR_STORAGE_SCANLINE && storage != EXR_STORAGE_TILED) {
        st = pn_error(err, PN_ERROR_UNSUPPORTED, "'%s': deep EXR images are not supported", path);
        goto done;
    }
    int64_t w = (int64_t)dw.max.x - dw.min.x + 1, h = (int64_t)dw.max.y - dw.min.y + 1;
    bool has[4] = {false, false, false, false}; /* R, G, B, Y */
    for (int i = 0; i < chl->num_channels; i++) {
        const exr_attr_chlist_entry_t *e = &chl->entries[i];
        const char *names[4] = {"R", "G", "B", "Y"};
        for (int k = 0; k < 4; k++)
            if (e->name.str && strcmp(e->name.str, names[k]) == 0) {
                if (e->x_sampling != 1 || e->y_sampling != 1) {
                    st = pn_error(err, PN_ERROR_UNSUPPORTED,
                                  "'%s': subsampled EXR channel '%s' is not supported", path,
                                  names[k]);
                    goto done;
                }
                has[k] = true;
            }
    }
    bool rgb = has[0] && has[1] && has[2];
    if (!rgb && !has[3]) {
        st = pn_error(err, PN_ERROR_UNSUPPORTED,
                      "'%s': EXR image has neither R, G, B channels nor a Y channel", path);
        goto done;
    }
    if (w <= 0 || h <= 0 || w > PN_IMAGE_MAX_DIM || h > PN_IMAGE_MAX_DIM) {
        st = pn_error(err, PN_ERROR_PARSE,
                      "'%s': image size %lldx%lld is out of range (sides 1..%u, at most 2^28 pixels)",
                      path, (long long)w, (long long)h, PN_IMAGE_MAX_DIM);
        goto done;
    }
    if (lim && (uint64_t)w * (uint64_t)h > lim->max_pixels) {
        st = pn_error(err, PN_ERROR_SCENE, "'%s': a %lldx%lld image exceeds %s", path, (long long)w, (long long)h,
                      lim->what ? lim->what : "the size allowed");
        goto done;
    }
    {
        /* every chunk takes its 8-byte offset-table entry and at least a 4-byte coordinate, a 4-byte size and a
         * byte of data: a file too small for the chunks its data window implies is refused before the image is
         * allocated (a 543-byte file claiming 16384 x 16384 allocated and zeroed 3 GB first) */
        int32_t chunks = 0;
        struct stat sb;
        if ((rv = exr_get_chunk_count(ctxt, 0, &chunks)) != EXR_ERR_SUCCESS) {
            st = read_failure(&s, rv, path, err);
            goto done;
        }
        if (fstat(s.fd, &sb) == 0 && (uint64_t)sb.st_size < 17u * (uint64_t)(chunks > 0 ? chunks : 0)) {
            st = pn_error(err, PN_ERROR_PARSE, "'%s': EXR file is truncated: %lld bytes cannot hold the %d chunks "
                          "of its %lldx%lld data window", path, (long long)sb.st_size, (int)chunks, (long long)w,
                          (long long)h);
            goto done;
        }
    }
    st = image_alloc(out, (uint32_t)w, (uint32_t)h, rgb ? 3u : 1u, path, err);
    if (st != PN_OK)
        goto done;
    memset(out->data, 0, (size_t)w * (size_t)h * out->channels * sizeof(float));
    rv = decode_all(ctxt, storage, &dw, out, rgb);
    if (rv != EXR_ERR_SUCCESS)
        st = read_failure(&s, rv, path, err);
done:
    if (ctxt)
        exr_finish(&ctxt);
    close(s.fd);
    if (st != PN_OK)
        image_free(out);
    return st;
}

pn_status image_write_exr(const char *path, const image *img, errbuf *err)
{
    static const char *const names[4][4] = {
        {"Y"}, {NULL}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
    uint32_t c = img->channels;
    if (c != 1 && c != 3 && c != 4)
        return pn_error(err, PN_ERROR_UNSUPPORTED, "'%s': EXR output needs 1, 3 or 4 channels, not %u",
                        path, c);
    exr_stream s = {.fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0666)};
    if (s.fd < 0)
        return pn_error(err, PN_ERROR_IO, "cannot open '%s': %s", path, strerror(errno));

    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = silent_error_handler;
    init.user_data = &s;
    init.write_fn = stream_write;
    exr_context_t ctxt = NULL;
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    bool enc_inited = false;
    int part = 0;
    int32_t lines = 0;
    exr_result_t rv = exr_start_write(&ctxt, path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_add_part(ctxt, NULL, EXR_STORAGE_SCANLINE, &part);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_initialize_required_attr_simple(ctxt, part, (int32_t)img->width,
                                                 (int32_t)img->height, EXR_COMPRESSION_ZIP);
    for (uint32_t k = 0; k < c && rv == EXR_ERR_SUCCESS; k++)
        rv = exr_add_channel(ctxt, part, names[c - 1][k], EXR_PIXEL_FLOAT,
                             EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_write_header(ctxt);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_get_scanlines_per_chunk(ctxt, part, &lines);
    if (rv == EXR_ERR_SUCCESS && lines <= 0)
        rv = EXR_ERR_INVALID_ARGUMENT;
    for (int64_t y = 0; rv == EXR_ERR_SUCCESS && y < (int64_t)img->height; y += lines) {
        exr_chunk_info_t ci;
        rv = exr_write_scanline_chunk_info(ctxt, part, (int)y, &ci);
        if (rv != EXR_ERR_SUCCESS)
            break;
        rv = enc_inited ? exr_encoding_update(ctxt, part, &ci, &enc)
                        : exr_encoding_initialize(ctxt, part, &ci, &enc);
        if (rv != EXR_ERR_SUCCESS)
            break;
        for (int16_t i = 0; i < enc.channel_count; i++) {
            exr_coding_channel_info_t *ch = &enc.channels[i];
            uint32_t slot = 0;
            while (slot < c && strcmp(ch->channel_name, names[c - 1][slot]) != 0)
                slot++;
            const float *src = img->data + (size_t)ci.start_y * img->width * c + slot;
            ch->encode_from_ptr = (const uint8_t *)src;
            ch->user_pixel_stride = (int32_t)(c * sizeof(float));
            ch->user_line_stride = (int32_t)((size_t)img->width * c * sizeof(float));
            ch->user_data_type = EXR_PIXEL_FLOAT;
            ch->user_bytes_per_element = (int16_t)sizeof(float);
        }
        if (!enc_inited) {
            rv = exr_encoding_choose_default_routines(ctxt, part, &enc);
            if (rv != EXR_ERR_SUCCESS)
                break;
            enc_inited = true;
        }
        rv = exr_encoding_run(ctxt, part, &enc);
    }
    if (enc_inited || enc.channels)
        exr_encoding_destroy(ctxt, &enc);
    if (ctxt) {
        exr_result_t frv = exr_finish(&ctxt);
        if (rv == EXR_ERR_SUCCESS)
            rv = frv;
    }
    int crv = close(s.fd);
    if (rv == EXR_ERR_SUCCESS && crv != 0)
        s.err_no = errno;
    if (rv != EXR_ERR_SUCCESS || s.err_no) {
        unlink(path);
        if (s.err_no)
            return pn_error(err, PN_ERROR_IO, "cannot write '%s': %s", path, strerror(s.err_no));
        return pn_error(err, PN_ERROR_INTERNAL, "cannot write '%s': OpenEXR: %s", path,
                        exr_get_default_error_message(rv));
    }
    return PN_OK;
}
