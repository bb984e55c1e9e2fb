/* SPDX-License-Identifier: Apache-2.0 */
#include "app/usb_device.h"

#include <string.h>

#include "protocol/gk_hid_report.h"

/* USB 2.0 table 9-2 (bmRequestType), 9-4 (bRequest), 9-5 (descriptor types), 9-6 (features);
 * HID 1.11 sections 7.1 and 7.2 (class descriptors and requests). */
#define RT_DIR_IN 0x80u
#define RT_TYPE_MASK 0x60u
#define RT_TYPE_STANDARD 0x00u
#define RT_TYPE_CLASS 0x20u
#define RT_RECIP_MASK 0x1Fu
#define RT_RECIP_DEVICE 0u
#define RT_RECIP_INTERFACE 1u
#define RT_RECIP_ENDPOINT 2u

#define REQ_GET_STATUS 0u
#define REQ_CLEAR_FEATURE 1u
#define REQ_SET_FEATURE 3u
#define REQ_SET_ADDRESS 5u
#define REQ_GET_DESCRIPTOR 6u
#define REQ_GET_CONFIGURATION 8u
#define REQ_SET_CONFIGURATION 9u
#define REQ_GET_INTERFACE 10u
#define REQ_SET_INTERFACE 11u

#define HID_GET_REPORT 0x01u
#define HID_GET_IDLE 0x02u
#define HID_GET_PROTOCOL 0x03u
#define HID_SET_REPORT 0x09u
#define HID_SET_IDLE 0x0Au
#define HID_SET_PROTOCOL 0x0Bu
#define HID_REPORT_TYPE_INPUT 1u
#define HID_REPORT_TYPE_OUTPUT 2u

#define DESC_DEVICE 1u
#define DESC_CONFIGURATION 2u
#define DESC_STRING 3u
#define DESC_INTERFACE 4u
#define DESC_ENDPOINT 5u
#define DESC_HID 0x21u
#define DESC_HID_REPORT 0x22u

#define FEATURE_ENDPOINT_HALT 0u

#define STRING_MANUFACTURER 1u
#define STRING_PRODUCT 2u
#define STRING_SERIAL 3u

#define INTERFACE_NUMBER 0u
#define CONFIGURATION_VALUE 1u

typedef struct setup_packet {
  uint8_t bm_request_type;
  uint8_t b_request;
  uint16_t w_value;
  uint16_t w_index;
  uint16_t w_length;
} setup_packet;

static void put_u16(uint8_t *p, uint16_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)(v >> 8);
}

static void build_descriptors(gk_fw_usb_device *usb) {
  uint8_t *d = usb->device_desc;
  uint8_t *c = usb->config_desc;
  /* USB 2.0 table 9-8. Class 0: the class is given per interface. */
  d[0] = GK_FW_USB_DEVICE_DESC_BYTES;
  d[1] = DESC_DEVICE;
  put_u16(d + 2, 0x0200u); /* bcdUSB 2.0 (a full-speed-only 2.0 device) */
  d[4] = 0;
  d[5] = 0;
  d[6] = 0;
  d[7] = usb->ep0_mps;
  put_u16(d + 8, GK_HID_VENDOR_ID);
  put_u16(d + 10, GK_HID_PRODUCT_ID);
  put_u16(d + 12, GK_FW_USB_BCD_DEVICE);
  d[14] = STRING_MANUFACTURER;
  d[15] = STRING_PRODUCT;
  d[16] = STRING_SERIAL;
  d[17] = 1; /* bNumConfigurations */

  /* Configuration (table 9-10): bus-powered, no remote wakeup. */
  c[0] = 9;
  c[1] = DESC_CONFIGURATION;
  put_u16(c + 2, GK_FW_USB_CONFIG_DESC_BYTES);
  c[4] = 1; /* bNumInterfaces */
  c[5] = CONFIGURATION_VALUE;
  c[6] = 0;    /* iConfiguration */
  c[7] = 0x80; /* bmAttributes: bit 7 reserved, set to one */
  c[8] = GK_FW_USB_MAX_POWER_2MA;
  /* Interface (table 9-12): HID, no boot subclass. */
  c[9] = 9;
  c[10] = DESC_INTERFACE;
  c[11] = INTERFACE_NUMBER;
  c[12] = 0; /* bAlternateSetting */
  c[13] = 2; /* bNumEndpoints */
  c[14] = 3; /* bInterfaceClass HID */
  c[15] = 0;
  c[16] = 0;
  c[17] = 0;
  /* HID descriptor (HID 1.11 section 6.2.1), one report descriptor. */
  c[18] = GK_FW_USB_HID_DESC_BYTES;
  c[19] = DESC_HID;
  put_u16(c + 20, 0x0111u); /* bcdHID 1.11 */
  c[22] = 0;                /* bCountryCode: not localized */
  c[23] = 1;                /* bNumDescriptors */
  c[24] = DESC_HID_REPORT;
  put_u16(c + 25, (uint16_t)gk_hid_report_descriptor_size);
  /* Endpoints (table 9-13): interrupt, 64 bytes, every frame. */
  c[27] = 7;
  c[28] = DESC_ENDPOINT;
  c[29] = GK_FW_USB_EP_IN;
  c[30] = 0x03; /* interrupt */
  put_u16(c + 31, GK_FW_USB_EP_MPS);
  c[33] = GK_FW_USB_INTERVAL_MS;
  c[34] = 7;
  c[35] = DESC_ENDPOINT;
  c[36] = GK_FW_USB_EP_OUT;
  c[37] = 0x03;
  put_u16(c + 38, GK_FW_USB_EP_MPS);
  c[40] = GK_FW_USB_INTERVAL_MS;
}

void gk_fw_usb_device_init(gk_fw_usb_device *usb, const gk_fw_usb_port *port, uint8_t ep0_mps,
                           const char *serial, gk_fw_hid_link *hid, gk_fw_device *dev) {
  size_t i;
  memset(usb, 0, sizeof *usb);
  usb->port = *port;
  usb->hid = hid;
  usb->dev = dev;
  usb->ep0_mps = (ep0_mps == 8u || ep0_mps == 16u || ep0_mps == 32u) ? ep0_mps : 64u;
  for (i = 0; serial != NULL && serial[i] != '\0' && i < sizeof usb->serial - 1u; ++i) {
    const char ch = serial[i];
    usb->serial[i] = (ch >= 0x20 && ch < 0x7F) ? ch : '?';
  }
  usb->serial[i] = '\0';
  build_descriptors(usb);
  usb->state = GK_FW_USB_STATE_DEFAULT;
}

/* ---- endpoint 0 ---------------------------------------------------------------------------- */

static void ep0_stall(gk_fw_usb_device *usb) {
  usb->port.ep_stall(usb->port.ctx, 0x80u, 1);
  usb->port.ep_stall(usb->port.ctx, 0x00u, 1);
  usb->ep0_stage = GK_FW_USB_EP0_STALLED;
  usb->address_pending = 0;
  ++usb->stats.stalls;
}

/* Sends the next data-stage packet: at most ep0_mps bytes; a final zero-length packet when the
 * data ends on a packet boundary before wLength (USB 2.0 section 5.5.3: the host otherwise
 * waits for more). */
static void ep0_send_next(gk_fw_usb_device *usb) {
  const uint16_t n = usb->in_left < usb->ep0_mps ? usb->in_left : usb->ep0_mps;
  if (n == 0) usb->in_zlp = 0; /* this is the zero-length packet */
  (void)usb->port.ep_write(usb->port.ctx, 0, usb->in_data, n);
  usb->in_data += n;
  usb->in_left = (uint16_t)(usb->in_left - n);
  if (n < usb->ep0_mps) usb->in_zlp = 0; /* a short packet ends the stage by itself */
}

/* Starts an IN data stage of min(len, wLength) bytes (the host asks for at most wLength and a
 * shorter descriptor is sent whole, section 9.4.3). */
static void ep0_reply(gk_fw_usb_device *usb, const uint8_t *data, size_t len, uint16_t w_length) {
  const uint16_t n = (uint16_t)(len < w_length ? len : w_length);
  usb->in_data = data;
  usb->in_left = n;
  usb->in_zlp = (uint8_t)(n < w_length && (n % usb->ep0_mps) == 0u);
  usb->ep0_stage = GK_FW_USB_EP0_DATA_IN;
  /* The host may end the data stage early with its status OUT (Linux's first 64-byte read of
   * the device descriptor with an 8-byte endpoint 0): accept it at any packet. */
  usb->port.ep_arm_out(usb->port.ctx, 0);
  ep0_send_next(usb);
}

/* A request without data stage that succeeded: zero-length status IN. */
static void ep0_status_in(gk_fw_usb_device *usb) {
  usb->ep0_stage = GK_FW_USB_EP0_STATUS_IN;
  (void)usb->port.ep_write(usb->port.ctx, 0, NULL, 0);
}

static size_t make_string(gk_fw_usb_device *usb, const char *ascii) {
  size_t n = strlen(ascii);
  size_t i;
  if (n > (GK_FW_USB_STRING_DESC_MAX - 2u) / 2u) n = (GK_FW_USB_STRING_DESC_MAX - 2u) / 2u;
  usb->string_desc[0] = (uint8_t)(2u + 2u * n);
  usb->string_desc[1] = DESC_STRING;
  for (i = 0; i < n; ++i) put_u16(usb->string_desc + 2u + 2u * i, (uint16_t)(uint8_t)ascii[i]);
  return 2u + 2u * n;
}

/* GET_DESCRIPTOR (section 9.4.3; HID 1.11 section 7.1.1 for the class descriptors, which are
 * asked of the interface). Returns 0 when the descriptor exists and a data stage started. */
static int get_descriptor(gk_fw_usb_device *usb, const setup_packet *s) {
  const uint8_t type = (uint8_t)(s->w_value >> 8);
  const uint8_t index = (uint8_t)(s->w_value & 0xFFu);
  const uint8_t recipient = s->bm_request_type & RT_RECIP_MASK;
  if (recipient == RT_RECIP_DEVICE) {
    switch (type) {
      case DESC_DEVICE:
        if (index != 0) return -1;
        ep0_reply(usb, usb->device_desc, sizeof usb->device_desc, s->w_length);
        return 0;
      case DESC_CONFIGURATION:
        if (index != 0) return -1;
        ep0_reply(usb, usb->config_desc, sizeof usb->config_desc, s->w_length);
        return 0;
      case DESC_STRING: {
        size_t n;
        if (index == 0) {
          usb->string_desc[0] = 4;
          usb->string_desc[1] = DESC_STRING;
          put_u16(usb->string_desc + 2, GK_FW_USB_LANGID_EN_US);
          n = 4;
        } else if (index == STRING_MANUFACTURER) {
          n = make_string(usb, GK_FW_USB_MANUFACTURER);
        } else if (index == STRING_PRODUCT) {
          n = make_string(usb, GK_HID_PRODUCT_STRING);
        } else if (index == STRING_SERIAL) {
          n = make_string(usb, usb->serial);
        } else {
          return -1;
        }
        /* One language only: a string asked in another LANGID gets the en-US one rather than
         * a STALL (Windows asks with LANGID 0 at times), as section 9.6.7 leaves it open. */
        ep0_reply(usb, usb->string_desc, n, s->w_length);
        return 0;
      }
      default:
        /* Device qualifier and other-speed configuration included: a full-speed-only device
         * answers them with a request error (section 9.6.2). */
        return -1;
    }
  }
  if (recipient == RT_RECIP_INTERFACE && s->w_index == INTERFACE_NUMBER &&
      usb->state == GK_FW_USB_STATE_CONFIGURED) {
    if (type == DESC_HID_REPORT && index == 0) {
      ep0_reply(usb, gk_hid_report_descriptor, gk_hid_report_descriptor_size, s->w_length);
      return 0;
    }
    if (type == DESC_HID && index == 0) {
      ep0_reply(usb, usb->config_desc + GK_FW_USB_HID_DESC_OFFSET, GK_FW_USB_HID_DESC_BYTES,
                s->w_length);
      return 0;
    }
  }
  return -1;
}

static void set_configuration(gk_fw_usb_device *usb, uint8_t value) {
  if (value == 0) {
    if (usb->configuration != 0) {
      usb->port.ep_configure(usb->port.ctx, GK_FW_USB_EP_IN, 0);
      usb->port.ep_configure(usb->port.ctx, GK_FW_USB_EP_OUT, 0);
    }
    usb->configuration = 0;
    usb->state = GK_FW_USB_STATE_ADDRESS;
  } else {
    /* Section 9.4.7: (re)configuring resets the endpoints' toggles and halts. */
    usb->port.ep_configure(usb->port.ctx, GK_FW_USB_EP_IN, GK_FW_USB_EP_MPS);
    usb->port.ep_configure(usb->port.ctx, GK_FW_USB_EP_OUT, GK_FW_USB_EP_MPS);
    usb->port.ep_arm_out(usb->port.ctx, GK_FW_USB_EP_OUT & 0x0Fu);
    usb->configuration = value;
    usb->state = GK_FW_USB_STATE_CONFIGURED;
    usb->idle_4ms = 0;
    usb->last_in_us = usb->now_us;
  }
  usb->in_halted = 0;
  usb->out_halted = 0;
  usb->in_busy = 0;
}

/* Which interrupt endpoint wIndex names, or 0 for endpoint 0, or -1 for none we have. */
static int endpoint_of(const gk_fw_usb_device *usb, uint16_t w_index) {
  const uint8_t ep = (uint8_t)(w_index & 0xFFu);
  if ((w_index & 0xFF70u) != 0) return -1; /* reserved bits */
  if ((ep & 0x0Fu) == 0) return 0;
  if (usb->state != GK_FW_USB_STATE_CONFIGURED) return -1; /* section 9.4: Address state */
  if (ep == GK_FW_USB_EP_IN || ep == GK_FW_USB_EP_OUT) return ep;
  return -1;
}

static void set_halt(gk_fw_usb_device *usb, uint8_t ep, int halted) {
  usb->port.ep_stall(usb->port.ctx, ep, halted);
  if (ep == GK_FW_USB_EP_IN) {
    if (halted) usb->port.ep_cancel_in(usb->port.ctx, GK_FW_USB_EP_IN & 0x0Fu);
    /* A report queued before the halt is dropped with it; its bytes were taken from the HID
     * link already, so the host's decoder resynchronises at the next frame delimiter. */
    usb->in_halted = (uint8_t)halted;
    usb->in_busy = 0;
  } else {
    usb->out_halted = (uint8_t)halted;
    if (!halted) usb->port.ep_arm_out(usb->port.ctx, GK_FW_USB_EP_OUT & 0x0Fu);
  }
}

static int standard_request(gk_fw_usb_device *usb, const setup_packet *s) {
  const uint8_t recipient = s->bm_request_type & RT_RECIP_MASK;
  const int in = (s->bm_request_type & RT_DIR_IN) != 0;
  switch (s->b_request) {
    case REQ_GET_DESCRIPTOR:
      if (!in) return -1;
      return get_descriptor(usb, s);
    case REQ_SET_ADDRESS:
      if (in || recipient != RT_RECIP_DEVICE || s->w_value > 127u || s->w_index != 0 ||
          s->w_length != 0 || usb->state == GK_FW_USB_STATE_CONFIGURED) {
        return -1; /* section 9.4.6: not specified in the Configured state */
      }
      usb->pending_address = (uint8_t)s->w_value;
      if (usb->port.address_before_status) {
        usb->port.set_address(usb->port.ctx, usb->pending_address);
        usb->state = usb->pending_address ? GK_FW_USB_STATE_ADDRESS : GK_FW_USB_STATE_DEFAULT;
      } else {
        usb->address_pending = 1; /* applied when the status stage completes */
      }
      ep0_status_in(usb);
      return 0;
    case REQ_GET_CONFIGURATION:
      if (!in || recipient != RT_RECIP_DEVICE || s->w_value != 0 || s->w_index != 0 ||
          s->w_length != 1 || usb->state == GK_FW_USB_STATE_DEFAULT) {
        return -1;
      }
      usb->ep0_buf[0] = usb->configuration;
      ep0_reply(usb, usb->ep0_buf, 1, s->w_length);
      return 0;
    case REQ_SET_CONFIGURATION:
      if (in || recipient != RT_RECIP_DEVICE || s->w_index != 0 || s->w_length != 0 ||
          usb->state == GK_FW_USB_STATE_DEFAULT ||
          (s->w_value != 0 && s->w_value != CONFIGURATION_VALUE)) {
        return -1;
      }
      set_configuration(usb, (uint8_t)s->w_value);
      ep0_status_in(usb);
      return 0;
    case REQ_GET_STATUS: {
      if (!in || s->w_value != 0 || s->w_length != 2 || usb->state == GK_FW_USB_STATE_DEFAULT) {
        return -1;
      }
      usb->ep0_buf[0] = 0; /* device: bus-powered, no remote wakeup; interface: zero */
      usb->ep0_buf[1] = 0;
      if (recipient == RT_RECIP_DEVICE) {
        if (s->w_index != 0) return -1;
      } else if (recipient == RT_RECIP_INTERFACE) {
        if (s->w_index != INTERFACE_NUMBER || usb->state != GK_FW_USB_STATE_CONFIGURED) return -1;
      } else if (recipient == RT_RECIP_ENDPOINT) {
        const int ep = endpoint_of(usb, s->w_index);
        if (ep < 0) return -1;
        if (ep == GK_FW_USB_EP_IN) usb->ep0_buf[0] = usb->in_halted;
        if (ep == GK_FW_USB_EP_OUT) usb->ep0_buf[0] = usb->out_halted;
      } else {
        return -1;
      }
      ep0_reply(usb, usb->ep0_buf, 2, s->w_length);
      return 0;
    }
    case REQ_CLEAR_FEATURE:
    case REQ_SET_FEATURE: {
      /* Only ENDPOINT_HALT: no remote wakeup is declared and a full-speed device has no test
       * modes, so DEVICE_REMOTE_WAKEUP and TEST_MODE are request errors. */
      int ep;
      if (in || recipient != RT_RECIP_ENDPOINT || s->w_value != FEATURE_ENDPOINT_HALT ||
          s->w_length != 0) {
        return -1;
      }
      ep = endpoint_of(usb, s->w_index);
      if (ep < 0) return -1;
      /* Endpoint 0 is never halted by a request (section 9.4.5: its STALL clears at the next
       * SETUP); the request itself succeeds. */
      if (ep != 0) set_halt(usb, (uint8_t)ep, s->b_request == REQ_SET_FEATURE);
      ep0_status_in(usb);
      return 0;
    }
    case REQ_GET_INTERFACE:
      if (!in || recipient != RT_RECIP_INTERFACE || s->w_value != 0 ||
          s->w_index != INTERFACE_NUMBER || s->w_length != 1 ||
          usb->state != GK_FW_USB_STATE_CONFIGURED) {
        return -1;
      }
      usb->ep0_buf[0] = 0;
      ep0_reply(usb, usb->ep0_buf, 1, s->w_length);
      return 0;
    case REQ_SET_INTERFACE:
      /* The one alternate setting 0 is accepted (section 9.4.10 allows a STALL, but hosts do
       * send it); it resets the endpoints like a configuration. */
      if (in || recipient != RT_RECIP_INTERFACE || s->w_value != 0 ||
          s->w_index != INTERFACE_NUMBER || s->w_length != 0 ||
          usb->state != GK_FW_USB_STATE_CONFIGURED) {
        return -1;
      }
      set_configuration(usb, usb->configuration);
      ep0_status_in(usb);
      return 0;
    default:
      return -1; /* SET_DESCRIPTOR, SYNCH_FRAME and anything unknown */
  }
}

/* HID 1.11 section 7.2: class requests to the interface, in the Configured state. */
static int hid_request(gk_fw_usb_device *usb, const setup_packet *s) {
  const uint8_t report_type = (uint8_t)(s->w_value >> 8);
  const uint8_t report_id = (uint8_t)(s->w_value & 0xFFu);
  const int in = (s->bm_request_type & RT_DIR_IN) != 0;
  if ((s->bm_request_type & RT_RECIP_MASK) != RT_RECIP_INTERFACE ||
      s->w_index != INTERFACE_NUMBER || usb->state != GK_FW_USB_STATE_CONFIGURED) {
    return -1;
  }
  switch (s->b_request) {
    case HID_GET_REPORT:
      /* The stream goes through the interrupt pipe only, so that its bytes keep their order:
       * GET_REPORT(Input) returns a well-formed report carrying no stream bytes (length byte 0).
       * HID 1.11 section 7.2.1: the request is not meant for polling. No feature reports. */
      if (!in || report_id != 0 || report_type != HID_REPORT_TYPE_INPUT || s->w_length == 0) {
        return -1;
      }
      memset(usb->ep0_buf, 0, sizeof usb->ep0_buf);
      ep0_reply(usb, usb->ep0_buf, GK_HID_REPORT_BYTES, s->w_length);
      return 0;
    case HID_SET_REPORT:
      /* An output report on the control pipe (hidapi's hid_write() when a device has no OUT
       * endpoint, or HIDIOCSOUTPUT): 1..64 bytes, delivered when the data stage is complete. */
      if (in || report_id != 0 || report_type != HID_REPORT_TYPE_OUTPUT || s->w_length == 0 ||
          s->w_length > GK_HID_REPORT_BYTES) {
        if (!in && s->w_length > GK_HID_REPORT_BYTES) ++usb->stats.refused_reports;
        return -1;
      }
      usb->out_expected = s->w_length;
      usb->out_received = 0;
      usb->ep0_stage = GK_FW_USB_EP0_DATA_OUT;
      usb->port.ep_arm_out(usb->port.ctx, 0);
      return 0;
    case HID_GET_IDLE:
      if (!in || (s->w_value >> 8) != 0 || report_id != 0 || s->w_length != 1) return -1;
      usb->ep0_buf[0] = usb->idle_4ms;
      ep0_reply(usb, usb->ep0_buf, 1, s->w_length);
      return 0;
    case HID_SET_IDLE:
      /* wValue: duration (4 ms units) high, report ID low; 0 means "only on new data", which
       * is what a stream wants. A nonzero period makes the device send an empty report when
       * nothing else went out for that long (section 7.2.4): it carries no stream bytes. */
      if (in || report_id != 0 || s->w_length != 0) return -1;
      usb->idle_4ms = (uint8_t)(s->w_value >> 8);
      usb->last_in_us = usb->now_us;
      ep0_status_in(usb);
      return 0;
    case HID_GET_PROTOCOL:
    case HID_SET_PROTOCOL:
      return -1; /* only for boot-subclass interfaces (section 7.2.5/7.2.6) */
    default:
      return -1;
  }
}

void gk_fw_usb_device_setup(gk_fw_usb_device *usb, const uint8_t *setup, uint64_t now_us) {
  setup_packet s;
  int r = -1;
  usb->now_us = now_us;
  ++usb->stats.setups;
  /* A SETUP ends whatever transfer was in progress (section 8.5.3.3): drop its unsent data
   * and any address change whose status stage never completed. */
  if (usb->ep0_stage != GK_FW_USB_EP0_IDLE && usb->ep0_stage != GK_FW_USB_EP0_STALLED) {
    ++usb->stats.aborted;
  }
  usb->port.ep_cancel_in(usb->port.ctx, 0);
  usb->address_pending = 0;
  usb->ep0_stage = GK_FW_USB_EP0_IDLE;
  usb->in_left = 0;
  usb->in_zlp = 0;
  s.bm_request_type = setup[0];
  s.b_request = setup[1];
  s.w_value = (uint16_t)(setup[2] | (setup[3] << 8));
  s.w_index = (uint16_t)(setup[4] | (setup[5] << 8));
  s.w_length = (uint16_t)(setup[6] | (setup[7] << 8));
  /* Direction and wLength must agree: a device-to-host request without data is malformed. */
  if ((s.bm_request_type & RT_DIR_IN) && s.w_length == 0) {
    ep0_stall(usb);
    return;
  }
  switch (s.bm_request_type & RT_TYPE_MASK) {
    case RT_TYPE_STANDARD:
      r = standard_request(usb, &s);
      break;
    case RT_TYPE_CLASS:
      r = hid_request(usb, &s);
      break;
    default:
      r = -1; /* vendor requests: none */
      break;
  }
  if (r != 0) ep0_stall(usb);
}

static void host_bytes(gk_fw_usb_device *usb) {
  if (usb->on_host_bytes != NULL) usb->on_host_bytes(usb->on_host_bytes_ctx);
}

static void ep0_out(gk_fw_usb_device *usb, const uint8_t *data, size_t len) {
  switch (usb->ep0_stage) {
    case GK_FW_USB_EP0_DATA_IN:
    case GK_FW_USB_EP0_STATUS_OUT:
      /* The status stage (early or on time). Data here is a protocol error. */
      if (len != 0) {
        ep0_stall(usb);
        return;
      }
      if (usb->ep0_stage == GK_FW_USB_EP0_DATA_IN) usb->port.ep_cancel_in(usb->port.ctx, 0);
      usb->ep0_stage = GK_FW_USB_EP0_IDLE;
      usb->in_left = 0;
      return;
    case GK_FW_USB_EP0_DATA_OUT: {
      if (len > usb->ep0_mps || len > (size_t)(usb->out_expected - usb->out_received)) {
        /* More than wLength or than a packet: refuse the transfer whole. */
        ++usb->stats.refused_reports;
        ep0_stall(usb);
        return;
      }
      memcpy(usb->ep0_buf + usb->out_received, data, len);
      usb->out_received = (uint16_t)(usb->out_received + len);
      if (usb->out_received < usb->out_expected && len == usb->ep0_mps) {
        usb->port.ep_arm_out(usb->port.ctx, 0);
        return;
      }
      /* Complete (or ended by a short packet): hand the report to the command parser. A
       * report the HID link refuses fails the status stage with STALL. */
      host_bytes(usb);
      if (gk_fw_hid_link_out_report(usb->hid, usb->dev, usb->ep0_buf, usb->out_received,
                                    usb->now_us, usb->now_us) != GK_HID_OK) {
        ++usb->stats.refused_reports;
        ep0_stall(usb);
        return;
      }
      ++usb->stats.set_reports;
      ep0_status_in(usb);
      return;
    }
    default:
      /* An OUT where none belongs (idle, status IN queued, stalled). */
      ep0_stall(usb);
      return;
  }
}

void gk_fw_usb_device_out(gk_fw_usb_device *usb, uint8_t ep, const uint8_t *data, size_t len,
                          uint64_t now_us) {
  usb->now_us = now_us;
  if (ep == 0) {
    ep0_out(usb, data, len);
    return;
  }
  if (ep != (GK_FW_USB_EP_OUT & 0x0Fu) || usb->state != GK_FW_USB_STATE_CONFIGURED) return;
  if (len > GK_FW_USB_EP_MPS) {
    /* Babble from the controller: no report is longer than the endpoint. */
    ++usb->stats.refused_reports;
  } else {
    host_bytes(usb);
    if (gk_fw_hid_link_out_report(usb->hid, usb->dev, data, len, now_us, now_us) == GK_HID_OK) {
      ++usb->stats.out_reports;
    } else {
      ++usb->stats.refused_reports;
    }
  }
  if (!usb->out_halted) usb->port.ep_arm_out(usb->port.ctx, ep);
}

static void feed_in(gk_fw_usb_device *usb) {
  int idle_report = 0;
  size_t taken = 0;
  if (!gk_fw_usb_device_ready(usb) || usb->in_busy || usb->in_halted) return;
  if (!gk_fw_hid_link_next_in_report(usb->hid, usb->report)) {
    if (usb->idle_4ms == 0 || usb->now_us - usb->last_in_us < (uint64_t)usb->idle_4ms * 4000u) {
      return;
    }
    (void)gk_hid_report_pack(usb->report, &taken, NULL, 0);
    idle_report = 1;
  }
  if (usb->port.ep_write(usb->port.ctx, GK_FW_USB_EP_IN & 0x0Fu, usb->report,
                         GK_HID_REPORT_BYTES) != 0) {
    return; /* cannot happen while in_busy is tracked; the bytes are lost if it does */
  }
  usb->in_busy = 1;
  usb->last_in_us = usb->now_us;
  ++usb->stats.in_reports;
  if (idle_report) ++usb->stats.idle_reports;
}

void gk_fw_usb_device_in_done(gk_fw_usb_device *usb, uint8_t ep) {
  if (ep == 0) {
    switch (usb->ep0_stage) {
      case GK_FW_USB_EP0_DATA_IN:
        if (usb->in_left > 0 || usb->in_zlp) {
          ep0_send_next(usb);
        } else {
          usb->ep0_stage = GK_FW_USB_EP0_STATUS_OUT; /* ep 0 OUT is armed since the SETUP */
        }
        return;
      case GK_FW_USB_EP0_STATUS_IN:
        if (usb->address_pending) {
          usb->address_pending = 0;
          usb->port.set_address(usb->port.ctx, usb->pending_address);
          usb->state = usb->pending_address ? GK_FW_USB_STATE_ADDRESS : GK_FW_USB_STATE_DEFAULT;
        }
        usb->ep0_stage = GK_FW_USB_EP0_IDLE;
        return;
      default:
        return;
    }
  }
  if (ep == (GK_FW_USB_EP_IN & 0x0Fu)) {
    usb->in_busy = 0;
    feed_in(usb);
  }
}

void gk_fw_usb_device_poll(gk_fw_usb_device *usb, uint64_t now_us) {
  usb->now_us = now_us;
  feed_in(usb);
}

void gk_fw_usb_device_bus_reset(gk_fw_usb_device *usb) {
  if (usb->ep0_stage != GK_FW_USB_EP0_IDLE && usb->ep0_stage != GK_FW_USB_EP0_STALLED) {
    ++usb->stats.aborted;
  }
  ++usb->stats.bus_resets;
  if (usb->configuration != 0) {
    usb->port.ep_configure(usb->port.ctx, GK_FW_USB_EP_IN, 0);
    usb->port.ep_configure(usb->port.ctx, GK_FW_USB_EP_OUT, 0);
  }
  usb->port.set_address(usb->port.ctx, 0);
  usb->state = GK_FW_USB_STATE_DEFAULT;
  usb->suspended = 0;
  usb->configuration = 0;
  usb->address_pending = 0;
  usb->ep0_stage = GK_FW_USB_EP0_IDLE;
  usb->in_left = 0;
  usb->in_zlp = 0;
  usb->in_halted = 0;
  usb->out_halted = 0;
  usb->in_busy = 0;
  usb->idle_4ms = 0;
}

void gk_fw_usb_device_suspend(gk_fw_usb_device *usb) {
  if (!usb->suspended) ++usb->stats.suspends;
  usb->suspended = 1;
}

void gk_fw_usb_device_resume(gk_fw_usb_device *usb) { usb->suspended = 0; }

int gk_fw_usb_device_ready(const gk_fw_usb_device *usb) {
  return usb->state == GK_FW_USB_STATE_CONFIGURED && !usb->suspended;
}
